"""How often does exploration noise alone reach MountainCarContinuous-v0's flag in one episode?

    python benchmarks/ou_noise_reach.py [--episodes 400] [--sigma 0.5] [--theta 0.15]

Acts with the noise alone (a zero action plus the noise, clipped to [-1, 1]; no policy) in
Gymnasium's env, for TorchRL's `OrnsteinUhlenbeckProcessModule` as `algo.ou_noise` builds it (noise +=
theta (0 - noise) dt + sigma sqrt(dt) N(0, 1), from 0 at the episode start) at several dt, and for
uniform random actions (SAC's warm-up). A recipe's exploration must reach the flag before SAC can learn that
it pays; docs/algorithms/sac.md "MountainCarContinuous: exploration by correlated noise
(`algo.ou_noise`)" reads this table.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np
import torch
from tensordict import TensorDict
from torchrl.data import Bounded
from torchrl.modules import OrnsteinUhlenbeckProcessModule


def reach(make_action, episodes: int, seed: int) -> tuple[float, float | None]:
    """Fraction of episodes reaching the flag, and the median step it was reached at."""
    envs = gym.vector.SyncVectorEnv([lambda: gym.make("MountainCarContinuous-v0")] * episodes,
                                    autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)
    envs.reset(seed=seed)
    torch.manual_seed(seed)
    state = TensorDict({"action": torch.zeros(episodes, 1), "is_init": torch.ones(episodes, 1, dtype=torch.bool)},
                       [episodes])
    reached_at = np.full(episodes, -1)  # each copy's first episode only
    for t in range(999):
        state = make_action(state.set("action", torch.zeros(episodes, 1)))
        state["is_init"].fill_(False)
        _, _, terminated, _, _ = envs.step(state["action"].numpy())
        reached_at[terminated & (reached_at < 0)] = t
        if (reached_at >= 0).all():
            break
    envs.close()
    hit = reached_at >= 0
    return hit.mean(), (float(np.median(reached_at[hit])) if hit.any() else None)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=400)
    p.add_argument("--sigma", type=float, default=0.5)
    p.add_argument("--theta", type=float, default=0.15)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    print("| noise | correlation time (steps), 1 / (theta dt) | episodes reaching the flag | median step reached |")
    print("|---|---|---|---|")
    spec = Bounded(-1.0, 1.0, (1,))
    for dt in (0.01, 0.03, 0.1, 0.3, 1.0):
        ou = OrnsteinUhlenbeckProcessModule(spec, eps_init=1.0, eps_end=1.0, annealing_num_steps=1, theta=args.theta,
                                            sigma=args.sigma, dt=dt)
        frac, median = reach(ou, args.episodes, args.seed)
        print(f"| OU, sigma {args.sigma}, dt {dt} | {1 / (args.theta * dt):.0f} | {frac:.1%} | {median} |")
    frac, median = reach(lambda td: td.set("action", torch.rand(td.shape[0], 1) * 2 - 1), args.episodes, args.seed)
    print(f"| uniform in [-1, 1] (the warm-up) | 0 | {frac:.1%} | {median} |")


if __name__ == "__main__":
    main()

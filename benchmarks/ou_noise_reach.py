"""How often does exploration noise alone reach MountainCarContinuous-v0's flag in one episode?

    python benchmarks/ou_noise_reach.py [--episodes 400] [--sigma 0.5] [--theta 0.15]

Acts with the noise alone (action = clip(noise, -1, 1), no policy) in Gymnasium's env, for
Ornstein-Uhlenbeck noise with TorchRL's update (`OrnsteinUhlenbeckProcessModule`: noise += theta
(0 - noise) dt + sigma sqrt(dt) N(0, 1), from 0 at each episode start) at several dt, and for uniform
random actions (SAC's warm-up). A recipe's exploration must reach the flag before SAC can learn that
it pays; README "SAC on MountainCarContinuous" reads this table.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np


def reach(make_action, episodes: int, seed: int) -> tuple[float, float | None]:
    """Fraction of episodes reaching the flag, and the median step it was reached at."""
    envs = gym.vector.SyncVectorEnv([lambda: gym.make("MountainCarContinuous-v0")] * episodes,
                                    autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)
    envs.reset(seed=seed)
    rng = np.random.default_rng(seed)
    noise = np.zeros((episodes, 1))
    reached_at = np.full(episodes, -1)
    for t in range(999):
        noise, action = make_action(noise, rng)
        _, _, terminated, truncated, _ = envs.step(action.astype(np.float32))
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
    for dt in (0.01, 0.03, 0.1, 0.3, 1.0):
        def ou(noise, rng, dt=dt):
            noise = noise + args.theta * (0 - noise) * dt + args.sigma * np.sqrt(dt) * rng.standard_normal(noise.shape)
            return noise, np.clip(noise, -1, 1)
        # Each episode is one env copy's first episode: copies that finished stop counting (reached_at).
        frac, median = reach(ou, args.episodes, args.seed)
        print(f"| OU, sigma {args.sigma}, dt {dt} | {1 / (args.theta * dt):.0f} | {frac:.1%} | {median} |")
    frac, median = reach(lambda noise, rng: (noise, rng.uniform(-1, 1, noise.shape)), args.episodes, args.seed)
    print(f"| uniform in [-1, 1] (the warm-up) | 0 | {frac:.1%} | {median} |")


if __name__ == "__main__":
    main()

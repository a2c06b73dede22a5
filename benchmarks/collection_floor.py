"""How close to the plain loop the defaults' maths could get if collection were hand-written:
TorchRL's `DQNLoss` (compiled, fused Adam, as the trainer has it), `HardUpdate`, epsilon schedule and
replay storage are kept, but the env/collector layer is replaced by Gymnasium envs stepped in a list
with the Q-network called on a plain tensor, and the storage is written and read directly (no
`TensorDictReplayBuffer` calls). A probe for the throughput decision, not a training path.

    python benchmarks/collection_floor.py [--updates 6000] [--repeats 2]

Each repeat times benchmarks/throughput.py's plain loop, then this loop, in one process; the layout
is the defaults' (4 copies x 1 step + 1 update of 256 per iteration), epsilon at the schedule's end
under the 0.1 floor (random 10.9% of the time), the shaped reward, time-limit ends terminal.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from tensordict import TensorDict

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "benchmarks"))
from conftest import compose_config  # noqa: E402
from throughput import final_epsilon, plain_loop  # noqa: E402


def hand_collected_loop(cfg, updates: int, num_envs: int = 4, capacity: int = 100_000, seed: int = 0) -> float:
    from rlpipe.algos.dqn import make_agent
    from rlpipe.envs import make_env
    from rlpipe.update import make_update

    epsilon = final_epsilon(cfg)
    agent = make_agent(cfg.algo, make_env(cfg.env, train=True, seed=seed), iterations=updates)
    q_net = agent.policy.module[0].module  # the MLP inside QValueActor
    update = make_update(agent, compile=True)
    storage = agent.replay_buffer.storage
    envs = [gym.make("MountainCar-v0") for _ in range(num_envs)]
    obs = np.stack([env.reset(seed=seed + i)[0] for i, env in enumerate(envs)])
    rng = np.random.default_rng(seed)
    pos = size = 0

    def collect(eps: float) -> None:
        nonlocal pos, size
        with torch.no_grad():
            action = q_net(torch.from_numpy(obs)).argmax(-1).numpy()
        action = np.where(rng.random(num_envs) < eps, rng.integers(3, size=num_envs), action)
        nxt = np.empty_like(obs)
        reward, terminated, truncated = (np.empty(num_envs, t) for t in (np.float32, bool, bool))
        for i, env in enumerate(envs):
            nxt[i], reward[i], terminated[i], truncated[i], _ = env.step(int(action[i]))
        reward += 0.1 * (nxt[:, 0] + 1.2) + 0.1 * np.abs(nxt[:, 1])
        done = terminated | truncated  # time-limit ends terminal, as in the defaults
        column = lambda x: torch.from_numpy(x)[:, None]  # noqa: E731
        batch = TensorDict({"observation": torch.from_numpy(obs.copy()), "action": torch.from_numpy(action),
                            "next": {"observation": torch.from_numpy(nxt.copy()), "reward": column(reward),
                                     "terminated": column(done), "truncated": column(truncated),
                                     "done": column(done)}}, batch_size=[num_envs])
        storage.set(torch.arange(pos, pos + num_envs) % capacity, batch)
        pos, size = (pos + num_envs) % capacity, min(size + num_envs, capacity)
        for i, env in enumerate(envs):
            obs[i] = env.reset()[0] if done[i] else nxt[i]

    def iterations(n: int) -> float:
        start = time.perf_counter()
        for _ in range(n):
            collect(epsilon)
            update(storage.get(torch.randint(size, (256,))))  # the target networks' step included
            for schedule in agent.schedules:
                schedule.step()
        return n / (time.perf_counter() - start)

    for _ in range(-(-10_000 // num_envs)):
        collect(1.0)
    iterations(500)  # torch.compile's warm-up
    return iterations(updates)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--updates", type=int, default=6000)
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(1)
    # The defaults, at the end of the epsilon schedule
    cfg = compose_config(["algo.exploration.eps_init=0.01", "algo.exploration.eps_end=0.01"])
    epsilon = final_epsilon(cfg)
    print("| plain loop | TorchRL loss path, hand-written collection | ratio |\n|---|---|---|")
    for _ in range(args.repeats):
        plain = plain_loop(args.updates, 4, 4, 1, epsilon, fused=False)
        probe = hand_collected_loop(cfg, args.updates)
        print(f"| {plain:.0f} | {probe:.0f} | {probe / plain:.2f} |", flush=True)


if __name__ == "__main__":
    main()

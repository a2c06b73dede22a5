"""Trainer iterations/s next to a minimal plain PyTorch + Gymnasium loop of the same maths, measured
in one process, alternating, so that the machine's noise hits both alike.

    python benchmarks/throughput.py [--iterations 6000] [--repeats 2]

Both loops: the `algo=dqn env=mountaincar` maths (undiscounted, time-limit ends terminal) on
MountainCar-v0 with `num_envs` copies x `4 / num_envs` steps per iteration (4 frames; the defaults
use 1 x 4), an epsilon-greedy 2-100-50-3 Q-network at epsilon 0.01 (the end of the schedule, where
125k of the 150k iterations run), a 100k FIFO replay, one Adam step on a batch of 256 per iteration, a
hard target update every 1000 steps. The plain loop is eager, as a reader would write it; the trainer runs with its
defaults (`trainer.compile=true`) and is timed from its own per-interval rates once compiled.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from torch import nn

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))


def plain_loop(iterations: int, num_envs: int, seed: int = 0, warmup: int = 10_000 // 4) -> float:
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    env = gym.vector.SyncVectorEnv([lambda: gym.make("MountainCar-v0")] * num_envs,
                                   autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)
    obs, _ = env.reset(seed=seed)

    def net():
        return nn.Sequential(nn.Linear(2, 100), nn.ReLU(), nn.Linear(100, 50), nn.ReLU(), nn.Linear(50, 3))

    q, target = net(), net()
    target.load_state_dict(q.state_dict())
    optimizer = torch.optim.Adam(q.parameters(), lr=5e-4)
    capacity, batch, gamma, steps_per_iteration = 100_000, 256, 1.0, 4 // num_envs
    b_obs, b_next = np.zeros((capacity, 2), np.float32), np.zeros((capacity, 2), np.float32)
    b_act, b_rew, b_term = np.zeros(capacity, np.int64), np.zeros(capacity, np.float32), np.zeros(capacity, np.float32)
    size = pos = 0

    def iteration(step: int, eps: float, learn: bool) -> None:
        nonlocal obs, size, pos
        for _ in range(steps_per_iteration):
            with torch.no_grad():
                action = q(torch.as_tensor(obs)).argmax(-1).numpy()
            explore = rng.random(num_envs) < eps
            action = np.where(explore, rng.integers(3, size=num_envs), action)
            nxt, reward, terminated, truncated, info = env.step(action)
            final = nxt.copy()
            if "final_obs" in info:  # SAME_STEP autoreset: nxt holds the reset obs of finished copies
                for i in np.flatnonzero(info["_final_obs"]):
                    final[i] = info["final_obs"][i]
            idx = (pos + np.arange(num_envs)) % capacity
            done = terminated | truncated  # time-limit ends terminal, as in the defaults
            b_obs[idx], b_next[idx], b_act[idx], b_rew[idx], b_term[idx] = obs, final, action, reward, done
            pos = (pos + num_envs) % capacity
            size = min(size + num_envs, capacity)
            obs = nxt
        if not learn:
            return
        i = rng.integers(size, size=batch)
        o, a, r = torch.from_numpy(b_obs[i]), torch.from_numpy(b_act[i]), torch.from_numpy(b_rew[i])
        n, d = torch.from_numpy(b_next[i]), torch.from_numpy(b_term[i])
        with torch.no_grad():
            y = r + gamma * (1.0 - d) * target(n).max(1).values
        loss = ((q(o).gather(1, a[:, None]).squeeze(1) - y) ** 2).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        if step % 1000 == 0:
            target.load_state_dict(q.state_dict())

    for step in range(warmup):
        iteration(step, 1.0, learn=False)
    start = time.perf_counter()
    for step in range(iterations):
        iteration(step, 0.01, learn=True)
    return iterations / (time.perf_counter() - start)


def trainer_loop(iterations: int, num_envs: int, compile: bool) -> float:
    from conftest import compose_config
    from rlpipe.run_outputs import read_metrics
    from rlpipe.trainer import train

    cfg = compose_config([
        f"trainer.iterations={iterations}", f"trainer.eval_every={iterations}", "trainer.log_every=250",
        "trainer.checkpoint_every=1000000", "trainer.progress_bar=false", "trainer.final_eval_episodes=1",
        "trainer.eval_episodes=1", f"trainer.compile={compile}", f"env.num_envs={num_envs}",
        "algo.exploration.eps_init=0.01", "algo.exploration.eps_end=0.01", "algo.exploration.base_epsilon=0",
    ])
    with tempfile.TemporaryDirectory() as run:
        train(cfg, Path(run))
        rows = read_metrics(Path(run) / "metrics.csv")
    # Per-interval rates once compiled (after 1000 iterations), without the final, evaluated row.
    return statistics.median(r["iterations_per_s"] for r in rows[1:-1] if r["iteration"] > 1000)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--iterations", type=int, default=6000)
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(1)
    print("| num_envs x steps | trainer (compile) | trainer (eager) | plain loop (eager) "
          "| ratio compile / plain | ratio eager / plain |")
    print("|---|---|---|---|---|---|")
    for num_envs in (4, 1):
        for _ in range(args.repeats):
            plain = plain_loop(args.iterations, num_envs)
            compiled = trainer_loop(args.iterations, num_envs, compile=True)
            eager = trainer_loop(args.iterations, num_envs, compile=False)
            print(f"| {num_envs} x {4 // num_envs} | {compiled:.0f} | {eager:.0f} | {plain:.0f} | "
                  f"{compiled / plain:.2f} | {eager / plain:.2f} |", flush=True)


if __name__ == "__main__":
    main()

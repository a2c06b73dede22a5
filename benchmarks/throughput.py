"""Trainer updates/s next to a minimal plain PyTorch + Gymnasium loop of the same maths, measured in
one process, alternating, so that the machine's noise hits both alike.

    python benchmarks/throughput.py [--updates 6000] [--repeats 2]

Rows: the `algo=dqn env=mountaincar` defaults (the tutorial's training) and its faster layout
`experiment=mountaincar_dqn_fast`. Each loop runs
that config's structure: `env.num_envs` copies x (`algo.frames_per_batch` / copies) steps per batch,
then `algo.updates_per_batch` Adam steps on minibatches of 256, i.e. 4 frames per update (the
tutorial's "iteration"); its maths: undiscounted, time-limit ends terminal, an epsilon-greedy
2-100-50-3 Q-network at epsilon 0.01 (the end of the schedule, where 125k of the 150k updates run),
a 100k FIFO replay, a hard target update every 1000 steps. The plain loop is eager, as a reader
would write it, with torch's default Adam, and again with `fused=True` (what the trainer uses); the
trainer runs with its defaults (`trainer.compile=true`) and is timed from its own per-interval rates
once compiled. Rates are updates/s: tutorial iterations (4 frames + 1 update) per second.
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


def plain_loop(updates: int, num_envs: int, frames_per_batch: int, updates_per_batch: int, fused: bool,
               seed: int = 0, warmup_frames: int = 10_000) -> float:
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    env = gym.vector.SyncVectorEnv([lambda: gym.make("MountainCar-v0")] * num_envs,
                                   autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)
    obs, _ = env.reset(seed=seed)

    def net():
        return nn.Sequential(nn.Linear(2, 100), nn.ReLU(), nn.Linear(100, 50), nn.ReLU(), nn.Linear(50, 3))

    q, target = net(), net()
    target.load_state_dict(q.state_dict())
    optimizer = torch.optim.Adam(q.parameters(), lr=5e-4, fused=fused)
    capacity, batch, gamma, steps_per_batch = 100_000, 256, 1.0, frames_per_batch // num_envs
    b_obs, b_next = np.zeros((capacity, 2), np.float32), np.zeros((capacity, 2), np.float32)
    b_act, b_rew, b_term = np.zeros(capacity, np.int64), np.zeros(capacity, np.float32), np.zeros(capacity, np.float32)
    size = pos = 0
    step = 0

    def collect(eps: float) -> None:
        nonlocal obs, size, pos
        for _ in range(steps_per_batch):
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

    def learn() -> None:
        nonlocal step
        i = rng.integers(size, size=batch)
        o, a, r = torch.from_numpy(b_obs[i]), torch.from_numpy(b_act[i]), torch.from_numpy(b_rew[i])
        n, d = torch.from_numpy(b_next[i]), torch.from_numpy(b_term[i])
        with torch.no_grad():
            y = r + gamma * (1.0 - d) * target(n).max(1).values
        loss = ((q(o).gather(1, a[:, None]).squeeze(1) - y) ** 2).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        step += 1
        if step % 1000 == 0:
            target.load_state_dict(q.state_dict())

    for _ in range(-(-warmup_frames // frames_per_batch)):
        collect(1.0)
    start = time.perf_counter()
    for _ in range(updates // updates_per_batch):
        collect(0.01)
        for _ in range(updates_per_batch):
            learn()
    return updates_per_batch * (updates // updates_per_batch) / (time.perf_counter() - start)


SETTINGS = ["trainer.log_every=25", "trainer.checkpoint_every=1000000", "trainer.progress_bar=false",
            "trainer.final_eval_episodes=1", "trainer.eval_episodes=1", "algo.exploration.eps_init=0.01",
            "algo.exploration.eps_end=0.01", "algo.exploration.base_epsilon=0"]


def trainer_loop(cfg, updates: int) -> float:
    from rlpipe.run_outputs import read_metrics
    from rlpipe.trainer import train

    iterations = updates // cfg.algo.updates_per_batch
    cfg.trainer.iterations = cfg.trainer.eval_every = iterations
    with tempfile.TemporaryDirectory() as run:
        train(cfg, Path(run))
        rows = read_metrics(Path(run) / "metrics.csv")
    # Per-interval rates once compiled (after a sixth of the run), without the final, evaluated row.
    rates = [r["iterations_per_s"] for r in rows[1:-1] if r["iteration"] > iterations // 6]
    return statistics.median(rates) * cfg.algo.updates_per_batch


def main() -> None:
    from conftest import compose_config

    parser = argparse.ArgumentParser()
    parser.add_argument("--updates", type=int, default=6000)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--also", nargs="*", default=[], metavar="OVERRIDES",
                        help='more rows, each one quoted string of overrides, e.g. "env.num_envs=32 '
                             'algo.frames_per_batch=32 algo.updates_per_batch=8 trainer.iterations=18750"')
    args = parser.parse_args()
    torch.set_num_threads(1)
    rows = {"defaults (algo=dqn env=mountaincar)": [], "experiment=mountaincar_dqn_fast":
            ["experiment=mountaincar_dqn_fast"], **{row: row.split() for row in args.also}}
    print("| config | copies x steps, updates | trainer (compile) | trainer (eager) | plain loop | "
          "plain loop, fused Adam | trainer / plain | trainer / plain fused |")
    print("|---|---|---|---|---|---|---|---|")
    for name, overrides in rows.items():
        cfg = compose_config([*overrides, *SETTINGS])
        n, f, u = cfg.env.num_envs, cfg.algo.frames_per_batch, cfg.algo.updates_per_batch
        for _ in range(args.repeats):
            plain = plain_loop(args.updates, n, f, u, fused=False)
            plain_fused = plain_loop(args.updates, n, f, u, fused=True)
            compiled = trainer_loop(compose_config([*overrides, *SETTINGS]), args.updates)
            eager = trainer_loop(compose_config([*overrides, *SETTINGS, "trainer.compile=false"]), args.updates)
            print(f"| {name} | {n} x {f // n}, {u} | {compiled:.0f} | {eager:.0f} | {plain:.0f} | {plain_fused:.0f} "
                  f"| {compiled / plain:.2f} | {compiled / plain_fused:.2f} |", flush=True)


if __name__ == "__main__":
    main()

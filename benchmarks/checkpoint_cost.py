"""Checkpoint save and load time and file size, for the state the trainer writes.

DQN MountainCar (the defaults) with its replay buffer full (100,000 transitions) and A2C
LunarLanderContinuous (tuned recipe; no buffer). Save: `save_checkpoint` (torch.save to a temp file,
fsync, rename); load: `torch.load(weights_only=True)` plus `Agent.load_state_dict`. Median of
--repeats.

    python benchmarks/checkpoint_cost.py --repeats 5
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import torch
from hydra import compose, initialize_config_dir

from rlpipe.algos import make_agent

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
from rlpipe.envs import make_env  # noqa: E402
from rlpipe.run_directory import load_checkpoint, save_checkpoint  # noqa: E402
from rlpipe.trainer import rng_state  # noqa: E402


def build(overrides: list[str]):
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("config", overrides=overrides)
    env = make_env(cfg.env, train=True, seed=0)
    agent = make_agent(cfg.algo, env, iterations=10)
    if agent.replay_buffer is not None:  # fill it to capacity with real transitions
        chunk = env.rollout(1000, break_when_any_done=False).reshape(-1)
        chunk = agent.postproc(chunk) if agent.postproc is not None else chunk
        while len(agent.replay_buffer) < cfg.algo.buffer_size:
            agent.replay_buffer.extend(chunk)
    return cfg, agent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    torch.set_num_threads(1)
    print("| run | replay buffer | checkpoint size (MB) | save (ms) | load (ms) |")
    print("|---|---|---|---|---|")
    for name, overrides in (("DQN MountainCar (defaults)", ["algo=dqn", "env=mountaincar"]),
                            ("A2C LunarLanderContinuous (tuned)", ["algo=a2c", "env=lunarlander_continuous"])):
        cfg, agent = build(overrides)
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "iter_00000001.pt"
            saves, loads = [], []
            for _ in range(args.repeats):
                state = {"agent": agent.state_dict(), "iteration": 1, "frames": 1, "rng": rng_state()}
                t0 = time.perf_counter()
                save_checkpoint(path, state)
                t1 = time.perf_counter()
                agent.load_state_dict(load_checkpoint(path)["agent"])
                t2 = time.perf_counter()
                saves.append(t1 - t0)
                loads.append(t2 - t1)
            rb = f"{len(agent.replay_buffer):,} transitions" if agent.replay_buffer is not None else "none"
            print(f"| {name} | {rb} | {path.stat().st_size / 1e6:.2f} | {statistics.median(saves) * 1e3:.0f} "
                  f"| {statistics.median(loads) * 1e3:.0f} |")


if __name__ == "__main__":
    main()

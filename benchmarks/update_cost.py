"""Milliseconds per gradient step of the trainer's update (the compiled loss, backward, Adam, the
target update and the replay draw, as the loop runs them), per config, with and without extra
overrides, each in its own process, alternating, so that the machine's noise hits both alike.

    python benchmarks/update_cost.py                      # the table in docs/benchmarks.md ("Update cost")
    python benchmarks/update_cost.py --configs "algo=sac env=pendulum num_seeds=3 ~trainer.compile_options.cpp" \
        --variants "" "+trainer.compile_options.cpp.simdlen=1" --repeats 3

Each measurement builds the run as `src/train.py` would (`rlpipe.trainer.setup`), fills the replay
buffer with the warm-up's random frames, takes `--warmup` gradient steps (compiling), then times
`--steps` more, the loop's own way: each iteration's minibatches (replay draws, or PPO's epochs) from
the last collected batch.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = [
    # The SAC tuned configs set cpp.simdlen=1 themselves: removed here, so that the variants compare.
    "algo=sac env=lunarlander_continuous num_seeds=3 algo.init_random_frames=2000 ~trainer.compile_options.cpp",
    "algo=sac env=pendulum num_seeds=3 ~trainer.compile_options.cpp",
    "algo=ppo env=lunarlander_continuous num_seeds=3",
    "algo=dqn env=mountaincar",
    "algo=dqn env=mountaincar num_seeds=8",
]
VARIANTS = ["", "+trainer.compile_options.cpp.simdlen=1"]


def measure(overrides: list[str], warmup: int, steps: int) -> float:
    sys.path.insert(0, str(ROOT / "tests"))
    from conftest import compose_config
    from rlpipe.trainer import setup

    run = setup(compose_config(["trainer.progress_bar=false", *overrides]), Path(tempfile.mkdtemp()) / "run",
                resume=False, member_seeds=None)
    agent, batches = run.agent, iter(run.collector)
    while True:  # the warm-up's random frames, then one batch of the policy's
        batch = next(batches)
        run.frames += batch.numel()
        if agent.replay_buffer is not None:
            agent.replay_buffer.extend(batch)
        if run.frames > run.warmup_frames:
            break
    if run.advantage is not None:  # PPO: GAE once per batch, as the trainer does
        batch = run.advantage(batch)

    def updates(n: int) -> None:  # n gradient steps, iteration after iteration (PPO: its epochs' minibatches)
        while n > 0:
            for minibatch in agent.minibatches(batch):
                run.update(minibatch)  # the target networks' step included
                n -= 1
                if n == 0:
                    return

    updates(warmup)
    start = time.perf_counter()
    updates(steps)
    elapsed = time.perf_counter() - start
    run.collector.shutdown()
    return 1e3 * elapsed / steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--configs", nargs="+", default=CONFIGS)
    parser.add_argument("--variants", nargs="+", default=VARIANTS, help="overrides added to each config")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--warmup", type=int, default=100, help="gradient steps before the timing (compiling)")
    parser.add_argument("--steps", type=int, default=600, help="gradient steps timed")
    parser.add_argument("--one", nargs="*", help=argparse.SUPPRESS)  # a child process: one measurement
    args = parser.parse_args()
    if args.one is not None:
        print(f"MS_PER_UPDATE {measure(args.one, args.warmup, args.steps):.4f}")
        return
    results: dict[tuple[str, str], list[float]] = {}
    for _ in range(args.repeats):
        for config in args.configs:
            for variant in args.variants:
                overrides = config.split() + variant.split()
                command = [sys.executable, __file__, "--warmup", str(args.warmup), "--steps", str(args.steps)]
                proc = subprocess.run([*command, "--one", *overrides], capture_output=True, text=True, check=True)
                ms = float(proc.stdout.split("MS_PER_UPDATE")[-1])
                results.setdefault((config, variant), []).append(ms)
                print(f"{config} {variant or '(as configured)'}: {ms:.2f} ms per update", flush=True)
    print("\n| config | " + " | ".join(v or "as configured" for v in args.variants) + " | ratio |")
    print("|---|" + "---|" * (len(args.variants) + 1))
    for config in args.configs:
        cells = [results[(config, v)] for v in args.variants]
        text = [" / ".join(f"{x:.2f}" for x in c) for c in cells]
        ratio = statistics.median(cells[-1]) / statistics.median(cells[0])
        print(f"| `{config}` | " + " | ".join(text) + f" | {ratio:.2f} |")


if __name__ == "__main__":
    main()

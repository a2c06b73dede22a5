"""A2C LunarLanderContinuous training frames per second against the number of parallel segments.

For each W in --workers: W worker processes (collector.num_workers=W, one env each) and, for the
same update maths, one process stepping W env copies (collector.num_workers=1 env.num_envs=W). Each run trains
--frames frames (collection + update, no evaluation inside the loop, eager update) through
src/train.py; the rate is the run's frames / its training-loop wall time (summary.json), so worker
start-up is not counted.

    python benchmarks/workers_fps.py --workers 1 2 4 8 --frames 32768
    python benchmarks/workers_fps.py --workers 2 4 8 --ray      # and Ray actors, in the same run
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def fps(overrides: list[str], iterations: int, run_dir: Path) -> float:
    cmd = [sys.executable, str(ROOT / "src" / "train.py"), "experiment=lunarlander_a2c_report",
           f"trainer.iterations={iterations}", f"trainer.eval_every={iterations + 1}",
           f"trainer.checkpoint_every={iterations + 1}", f"trainer.log_every={iterations + 1}",
           "trainer.eval_episodes=1", "trainer.final_eval_episodes=1", "trainer.compile=false",
           "trainer.progress_bar=false", f"hydra.run.dir={run_dir}", *overrides]
    subprocess.run(cmd, check=True, capture_output=True)
    s = json.loads((run_dir / "summary.json").read_text())
    return s["frames"] / s["wall_time_s"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2, 4, 8])
    parser.add_argument("--frames", type=int, default=32768)
    parser.add_argument("--num-steps", type=int, default=32)
    parser.add_argument("--ray", action="store_true", help="also Ray workers (collector=ray, the ray extra)")
    args = parser.parse_args()
    ray_col = " W Ray workers, frames/s |" if args.ray else ""
    print("| parallel segments W | frames per update | W worker processes, frames/s "
          f"| one process, W env copies, frames/s |{ray_col}")
    print("|---|---|---|---|" + ("---|" if args.ray else ""))
    with tempfile.TemporaryDirectory() as tmp:
        for w in args.workers:
            per_update = w * args.num_steps
            iterations = max(1, args.frames // per_update)
            common = [f"algo.num_steps={args.num_steps}"]
            multi = fps([*common, f"collector.num_workers={w}", "env.num_envs=1"],
                        iterations, Path(tmp) / f"multi{w}")
            single = fps([*common, "collector.num_workers=1", f"env.num_envs={w}"], iterations, Path(tmp) / f"sync{w}")
            ray = ""
            if args.ray:
                rate = fps([*common, "collector=ray", f"collector.num_workers={w}", "env.num_envs=1"], iterations,
                           Path(tmp) / f"ray{w}")
                ray = f" {rate:.0f} |"
            print(f"| {w} | {per_update} | {multi:.0f} | {single:.0f} |{ray}", flush=True)


if __name__ == "__main__":
    main()

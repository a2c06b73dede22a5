"""Markdown table of the runs under one or more directories (each run: a summary.json).

    python benchmarks/summarize.py [--reach R] outputs/benchmarks/dqn_mountaincar/tutorial ...

`--reach R` adds the frames and wall time of the first periodic evaluation (metrics.csv) whose mean
return was at least R.
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path


def first_reach(metrics_csv: Path, threshold: float) -> str:
    with metrics_csv.open() as f:
        for row in csv.DictReader(f):
            if row["eval_return_mean"] and float(row["eval_return_mean"]) >= threshold:
                return f"{int(row['frames']) / 1e6:.2f}M, {float(row['wall_time_s']) / 60:.1f} min"
    return "not reached"


def main(dirs: list[str], reach: float | None) -> None:
    reach_col = f" first eval >= {reach:g} (frames, time) |" if reach is not None else ""
    print("| runs | seed | final return, 100 episodes | last weights | best-evaluated weights (iteration) "
          f"| iterations | frames | wall time (min) | it/s |{reach_col}")
    print("|---|---|---|---|---|---|---|---|---|" + ("---|" if reach is not None else ""))
    for d in dirs:
        for path in sorted(Path(d).glob("**/summary.json")):
            s = json.loads(path.read_text())
            last, best = s["last_policy_return"], s["best_eval_policy_return"]
            extra = f" {first_reach(path.parent / 'metrics.csv', reach)} |" if reach is not None else ""
            print(f"| {Path(d).name} | {s['seed']} | **{s['final_return_mean']:.1f}** ({s['final_policy']}) "
                  f"| {last['mean']:.1f} +- {last['std']:.1f} | {best['mean']:.1f} +- {best['std']:.1f} "
                  f"({s['best_eval_iteration']}) | {s['iterations']} | {s['frames'] / 1e6:.2f}M "
                  f"| {s['wall_time_s'] / 60:.1f} | {s['iterations_per_s']:.0f} |{extra}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dirs", nargs="+")
    parser.add_argument("--reach", type=float, default=None)
    args = parser.parse_args()
    main(args.dirs, args.reach)

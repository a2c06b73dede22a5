"""Markdown table of the runs under one or more directories (each run: a summary.json).

    python benchmarks/summarize.py outputs/benchmarks/dqn_mountaincar/tutorial ...
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def main(dirs: list[str]) -> None:
    print("| runs | seed | final return, 100 episodes | last weights | best-evaluated weights (iteration) "
          "| iterations | wall time (min) | it/s |")
    print("|---|---|---|---|---|---|---|---|")
    for d in dirs:
        for path in sorted(Path(d).glob("**/summary.json")):
            s = json.loads(path.read_text())
            last, best = s["last_policy_return"], s["best_eval_policy_return"]
            print(f"| {Path(d).name} | {s['seed']} | **{s['final_return_mean']:.1f}** ({s['final_policy']}) "
                  f"| {last['mean']:.1f} +- {last['std']:.1f} | {best['mean']:.1f} +- {best['std']:.1f} "
                  f"({s['best_eval_iteration']}) | {s['iterations']} | {s['wall_time_s'] / 60:.1f} "
                  f"| {s['iterations_per_s']:.0f} |")


if __name__ == "__main__":
    main(sys.argv[1:])

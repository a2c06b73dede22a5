"""Markdown table of the runs under one or more directories (each run: a summary.json).

    python benchmarks/summarize.py outputs/benchmarks/dqn_mountaincar/tutorial ...
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def main(dirs: list[str]) -> None:
    print("| runs | seed | final return (mean +- std over episodes) | iterations | wall time (min) | it/s |")
    print("|---|---|---|---|---|---|")
    for d in dirs:
        for path in sorted(Path(d).glob("**/summary.json")):
            s = json.loads(path.read_text())
            print(f"| {Path(d).name} | {s['seed']} | {s['final_return_mean']:.1f} +- {s['final_return_std']:.1f} "
                  f"({s['final_eval_episodes']} ep.) | {s['iterations']} | {s['wall_time_s'] / 60:.1f} | "
                  f"{s['iterations_per_s']:.0f} |")


if __name__ == "__main__":
    main(sys.argv[1:])

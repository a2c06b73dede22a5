"""One table and one figure for a sweep: `python src/report.py outputs/multirun/<date>/<time>`.

Reads every finished run (summary.json) under DIR, groups the runs by config (their Hydra overrides
without `seed`, or else their parent directory), and writes DIR/report.md (per config: seeds, mean,
median, interquartile mean and a bootstrap 95% interval of the final eval return, frames, wall time)
and DIR/report.png (eval return vs frames, one line per config: the mean over seeds, with a band
from the lowest to the highest seed).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from rlpipe.run_outputs import atomic_write, read_metrics

COSMETIC = ("seed=", "trainer.progress_bar", "hydra.")  # overrides that do not make another config


def config_name(run: Path, root: Path) -> str:
    overrides = run / ".hydra" / "overrides.yaml"
    items = [str(o) for o in OmegaConf.load(overrides)] if overrides.is_file() else []
    named = [o for o in items if not o.startswith(COSMETIC)]
    if named:
        return " ".join(named)
    parent = run.parent.relative_to(root) if run.parent != root else Path(root.name)
    return str(parent) if items or not overrides.is_file() else "defaults"


def iqm(x: np.ndarray) -> float:
    """Interquartile mean: the mean of the middle 50% (scipy's trim_mean(x, 0.25))."""
    x = np.sort(x)
    cut = int(0.25 * len(x))
    return float(x[cut:len(x) - cut].mean())


def bootstrap_ci(x: np.ndarray, samples: int = 10_000, seed: int = 0) -> tuple[float, float]:
    """95% percentile interval of the mean over seeds, resampling seeds with replacement."""
    rng = np.random.default_rng(seed)
    means = rng.choice(x, size=(samples, len(x)), replace=True).mean(axis=1)
    return float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5))


def collect(root: Path) -> dict[str, list[dict]]:
    groups: dict[str, list[dict]] = defaultdict(list)
    for summary_path in sorted(root.glob("**/summary.json")):
        run = summary_path.parent
        groups[config_name(run, root)].append({"dir": run, "summary": json.loads(summary_path.read_text())})
    return dict(groups)


def table(groups: dict[str, list[dict]]) -> str:
    lines = ["| config | seeds | mean | median | IQM | 95% CI (bootstrap) | frames | wall time (min) |",
             "|---|---|---|---|---|---|---|---|"]
    for name, runs in groups.items():
        r = np.array([run["summary"]["final_return_mean"] for run in runs])
        lo, hi = bootstrap_ci(r)
        frames = sorted({run["summary"]["frames"] for run in runs})
        wall = np.array([run["summary"]["wall_time_s"] for run in runs]) / 60
        lines.append(f"| {name} | {len(r)} | {r.mean():.1f} | {np.median(r):.1f} | {iqm(r):.1f} | "
                     f"[{lo:.1f}, {hi:.1f}] | {', '.join(f'{f:,}' for f in frames)} | "
                     f"{wall.mean():.1f} ({wall.min():.1f}-{wall.max():.1f}) |")
    return "\n".join(lines) + "\n"


def figure(groups: dict[str, list[dict]], png: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.5))
    for name, runs in groups.items():
        curves = []
        for run in runs:
            rows = [m for m in read_metrics(run["dir"] / "metrics.csv") if m["eval_return_mean"] is not None]
            curves.append((np.array([m["frames"] for m in rows]), np.array([m["eval_return_mean"] for m in rows])))
        grid = np.linspace(0, min(c[0][-1] for c in curves), 200)
        ys = np.stack([np.interp(grid, x, y) for x, y in curves])
        (line,) = ax.plot(grid, ys.mean(0), label=f"{name} ({len(runs)} seeds)")
        ax.fill_between(grid, ys.min(0), ys.max(0), color=line.get_color(), alpha=0.2)
    ax.set(xlabel="Frames", ylabel="Eval return (periodic evaluation)", title="Eval return vs frames")
    ax.grid(True)
    ax.legend(fontsize="small")
    fig.tight_layout()
    atomic_write(png, lambda f: fig.savefig(f, format="png", dpi=100))
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dir", type=Path)
    args = parser.parse_args()
    groups = collect(args.dir)
    if not groups:
        sys.exit(f"report: no finished run (summary.json) under {args.dir}")
    md = table(groups)
    atomic_write(args.dir / "report.md", lambda f: f.write(md), mode="w")
    figure(groups, args.dir / "report.png")
    print(md + f"\nwritten: {args.dir / 'report.md'}, {args.dir / 'report.png'}")


if __name__ == "__main__":
    main()

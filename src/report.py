"""A report over seeds for a sweep or a several-seed run: `python src/report.py outputs/multirun/<date>/<time>`.

Reads every finished run (summary.json) under DIR, groups the runs by config (their Hydra overrides
without `seed`, or else their parent directory) and writes DIR/report/ (rlpipe/statistics.py has the
estimators, rliable's, on scipy):
- report.md: per config, its seeds, mean, median and interquartile mean (IQM) of the final return
  with the IQM's 95% stratified-bootstrap interval, frames and wall time; the probability that a run
  of one config beats a run of another on the same env; and, for configs run on several envs, the
  IQM of normalised scores (random = 0, Gymnasium's solved threshold = 1: reference_scores.json);
- curves.png: eval return vs frames, one line per config (the mean over seeds, a band from the
  lowest to the highest seed);
- profile.png: performance profiles, the fraction of runs above each score, with their intervals.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from rlpipe.run_outputs import atomic_write, read_metrics
from rlpipe.statistics import (
    iqm_with_interval,
    normalise,
    performance_profile,
    probability_of_improvement,
    reference_scores,
    score_key,
)

COSMETIC = ("seed=", "trainer.progress_bar", "hydra.")  # overrides that do not make another config


def config_name(run: Path, root: Path) -> str:
    overrides = run / ".hydra" / "overrides.yaml"
    items = [str(o) for o in OmegaConf.load(overrides)] if overrides.is_file() else []
    named = [o for o in items if not o.startswith(COSMETIC)]
    if named:
        return " ".join(named)
    parent = run.parent.relative_to(root) if run.parent != root else Path(root.name)
    return str(parent) if items or not overrides.is_file() else "defaults"


def env_key(run: Path, summary: dict) -> str:
    """The run's env as the reference table names it (its id, and its kwargs from config.yaml)."""
    config = run / "config.yaml"
    kwargs = OmegaConf.to_container(OmegaConf.load(config).env.get("kwargs", {})) if config.is_file() else {}
    return score_key(summary.get("env", "unknown"), kwargs)


def collect(root: Path) -> dict[str, list[dict]]:
    groups: dict[str, list[dict]] = defaultdict(list)
    for summary_path in sorted(root.glob("**/summary.json")):
        run = summary_path.parent
        summary = json.loads(summary_path.read_text())
        groups[config_name(run, root)].append({"dir": run, "summary": summary, "env": env_key(run, summary)})
    return dict(groups)


def finals(runs: list[dict]) -> np.ndarray:
    return np.array([run["summary"]["final_return_mean"] for run in runs])


def table(groups: dict[str, list[dict]]) -> str:
    lines = ["| config | seeds | mean | median | IQM | IQM 95% CI (bootstrap) | frames | wall time (min) |",
             "|---|---|---|---|---|---|---|---|"]
    for name, runs in groups.items():
        r = finals(runs)
        mid, lo, hi = iqm_with_interval([r])
        frames = sorted({run["summary"]["frames"] for run in runs})
        wall = np.array([run["summary"]["wall_time_s"] for run in runs]) / 60
        lines.append(f"| {name} | {len(r)} | {r.mean():.1f} | {np.median(r):.1f} | {mid:.1f} | "
                     f"[{lo:.1f}, {hi:.1f}] | {', '.join(f'{f:,}' for f in frames)} | "
                     f"{wall.mean():.1f} ({wall.min():.1f}-{wall.max():.1f}) |")
    return "\n".join(lines) + "\n"


def improvements(groups: dict[str, list[dict]]) -> str:
    """P(a run of X beats a run of Y), for each pair of configs on one env, with its interval."""
    rows = []
    for (x, xr), (y, yr) in itertools.permutations(groups.items(), 2):
        envs = {r["env"] for r in xr} | {r["env"] for r in yr}
        if len(envs) == 1 and x < y:
            p, lo, hi = probability_of_improvement([finals(xr)], [finals(yr)])
            rows.append(f"| {x} | {y} | {p:.2f} | [{lo:.2f}, {hi:.2f}] |")
    if not rows:
        return ""
    return ("\n## Probability of improvement\n\nP(X > Y): a run of X against a run of Y on the same env "
            "(ties count one half), with its 95% bootstrap interval.\n\n| X | Y | P(X > Y) | 95% CI |\n"
            "|---|---|---|---|\n" + "\n".join(rows) + "\n")


def across_envs(groups: dict[str, list[dict]]) -> str:
    """Configs that differ only in `env=` pooled: the IQM of their normalised scores over every env."""
    recipes: dict[str, dict[str, np.ndarray]] = defaultdict(dict)
    table_ = reference_scores()
    for name, runs in groups.items():
        envs = {r["env"] for r in runs}
        if len(envs) == 1 and table_.get(next(iter(envs)), {}).get("reference") is not None:
            recipe = " ".join(o for o in name.split() if not o.startswith("env=")) or "defaults"
            key = next(iter(envs))
            recipes[recipe][key] = normalise(finals(runs), key)
    rows = []
    for recipe, per_env in recipes.items():
        if len(per_env) > 1:
            mid, lo, hi = iqm_with_interval(list(per_env.values()))
            rows.append(f"| {recipe} | {', '.join(per_env)} | {sum(len(v) for v in per_env.values())} | "
                        f"{mid:.2f} | [{lo:.2f}, {hi:.2f}] |")
    if not rows:
        return ""
    return ("\n## Across envs\n\nScores normalised per env (random policy = 0, Gymnasium's solved threshold = 1; "
            "src/rlpipe/reference_scores.json); IQM over every run of every env, its interval from a "
            "bootstrap stratified by env.\n\n| config | envs | runs | IQM | 95% CI |\n|---|---|---|---|---|\n"
            + "\n".join(rows) + "\n")


def curves(groups: dict[str, list[dict]], png: Path) -> None:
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


def profiles(groups: dict[str, list[dict]], png: Path) -> None:
    """Each config's performance profile on its final returns (normalised where every run's env has
    a reference score, so configs on several envs share one axis)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    table_ = reference_scores()
    normalised = all(table_.get(r["env"], {}).get("reference") is not None for runs in groups.values() for r in runs)
    scores = {}
    for name, runs in groups.items():
        per_env = defaultdict(list)
        for r in runs:
            per_env[r["env"]].append(r["summary"]["final_return_mean"])
        scores[name] = [normalise(v, env) if normalised else np.array(v) for env, v in per_env.items()]
    everything = np.concatenate([np.concatenate(v) for v in scores.values()])
    taus = np.linspace(everything.min(), everything.max(), 101)
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for name, tasks in scores.items():
        point, lo, hi = performance_profile(tasks, taus)
        (line,) = ax.plot(taus, point, label=name)
        ax.fill_between(taus, lo, hi, color=line.get_color(), alpha=0.2)
    ax.set(xlabel="normalised score tau" if normalised else "final return tau",
           ylabel="fraction of runs with score > tau", title="Performance profile (95% bootstrap band)")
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
    out = args.dir / "report"
    md = "# Report\n\n" + table(groups) + improvements(groups) + across_envs(groups)
    atomic_write(out / "report.md", lambda f: f.write(md), mode="w")
    curves(groups, out / "curves.png")
    profiles(groups, out / "profile.png")
    print(md + f"\nwritten: {out}/report.md, curves.png, profile.png")


if __name__ == "__main__":
    main()

"""What a run leaves in its directory: metrics CSV (+ a TorchRL logger), curve, summary, train.log
(its checkpoints: rlpipe/run_directory.py).

Every file is written to a temporary name, fsynced and renamed, so a crash never leaves a
half-written checkpoint or summary behind.
"""

from __future__ import annotations

import csv
import json
import logging
import math
import os
import platform
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch

from rlpipe.errors import CollectorFailed, ConfigError, TrainingDiverged, TrainingInterrupted

# Then each loss term (`loss_actor`, `loss_qvalue`, ...: rlpipe.update.loss_terms; their sum is `loss`)
# and the algorithm's own values (`Agent.metrics`, e.g. DQN's epsilon). Runs saved before the terms had
# `loss` alone; readers take any columns.
METRIC_COLUMNS = ["iteration", "frames", "loss", "eval_return_mean", "eval_return_std", "wall_time_s",
                  "iterations_per_s"]


RUN_LOG = logging.getLogger("rlpipe.run")  # the run directory's train.log only (see attach_run_log)
RUN_LOG.propagate = False


def attach_run_log(run_dir: Path | None = None) -> None:
    """Sends `RUN_LOG` to the file handlers Hydra's job logging set up (`<run dir>/train.log`) and not
    to the console, which the entry points print to themselves: the run directory then keeps the
    run's summary lines, evaluations, result and any error line. `run_dir`: a resumed run's own
    directory, whose train.log its lines append to (Hydra's job log is in the new directory Hydra
    made for the `resume=` command, which keeps only that command's .hydra record)."""
    RUN_LOG.setLevel(logging.INFO)
    hydra_files = [h for h in logging.getLogger().handlers if isinstance(h, logging.FileHandler)]
    if run_dir is not None:
        own = logging.FileHandler(run_dir / "train.log", mode="a")
        if hydra_files:
            own.setFormatter(hydra_files[0].formatter)
        for handler in list(RUN_LOG.handlers):
            RUN_LOG.removeHandler(handler)
        hydra_files = [own]
    for handler in hydra_files:
        if handler not in RUN_LOG.handlers:
            RUN_LOG.addHandler(handler)


def rates(summary: dict, unit: str) -> str:
    """Frames/s, which means something for runs of a few long iterations too (a PPO run of long
    iterations printed "0 it/s"), then the iteration rate to three figures."""
    per_s = summary["seed_iterations_per_s"] if unit == "seed-iterations" else summary["iterations_per_s"]
    return f"{summary['frames_per_s']:,.0f} frames/s, {per_s:.3g} {unit}/s"


def result_lines(summary: dict, run_dir: Path) -> list[str]:
    """A finished run's result as train.log keeps it (src/train.py prints it too; rlpipe.train logs it)."""
    if "members" not in summary:
        tail = "" if "final_return_p5" not in summary else (
            f", 5th percentile {summary['final_return_p5']:.1f}, min {summary['final_return_min']:.1f}")
        return [f"final greedy return over {summary['final_eval_episodes']} episodes: "
                f"{summary['final_return_mean']:.1f} +- {summary['final_return_std']:.1f}{tail} "
                f"({rates(summary, 'iterations')}); run dir: {run_dir}"]
    seeds = summary["seeds"]  # several seeds: each member's final return, then over members
    return [f"final greedy return over {summary['final_eval_episodes']} episodes of each of {len(seeds)} members "
            f"(seeds {seeds[0]}..{seeds[-1]}): " + ", ".join(f"{v:.1f}" for v in summary["members"].values()),
            f"{len(seeds)} members (seeds {seeds[0]}..{seeds[-1]}): mean {summary['final_return_mean']:.1f}, "
            f"min {summary['final_return_min']:.1f}, max {summary['final_return_max']:.1f} "
            f"({rates(summary, 'seed-iterations')}); run dir: {run_dir}"]


def failure(err: BaseException) -> tuple[str, int] | None:
    """(train.log's error line, src/train.py's exit code) of an error a run stops with on purpose;
    None for any other (a bug: its traceback is the report)."""
    if isinstance(err, TrainingInterrupted):  # SIGINT / SIGTERM: saved, resumable, not finished
        return str(err), 128 + err.signum
    prefixes = [(ConfigError, "config error", 2), (TrainingDiverged, "training diverged", 3),
                (CollectorFailed, "collector failed", 4),
                (OSError, "error", 1)]  # e.g. a full disk while saving: the message names the last good checkpoint
    return next(((f"{prefix}: {err}", code) for kind, prefix, code in prefixes if isinstance(err, kind)), None)


def atomic_write(path: Path, write: Callable[[Any], None], mode: str = "wb") -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, mode) as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)  # mkstemp creates 0600 files
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_json(path: Path, data: dict[str, Any]) -> None:
    atomic_write(path, lambda f: json.dump(data, f, indent=2, sort_keys=True), mode="w")


def versions() -> dict[str, str]:
    import gymnasium
    import hydra
    import tensordict
    import torchrl

    return {"python": platform.python_version(), "torch": torch.__version__, "torchrl": torchrl.__version__,
            "tensordict": tensordict.__version__, "gymnasium": gymnasium.__version__, "hydra": hydra.__version__}


class MetricsLog:
    """One CSV row per logged iteration (always), mirrored to a tracker (a TorchRL Logger) when configured.

    TorchRL's own `CSVLogger` writes one file per scalar; a single table is easier to read and plot.
    """

    def __init__(self, path: Path, logger=None, keep_until_iteration: int | None = None,
                 extra_columns: list[str] = ()):
        self.path = path
        self.logger = logger
        columns = METRIC_COLUMNS + [c for c in extra_columns if c not in METRIC_COLUMNS]
        if keep_until_iteration is not None and path.exists():  # a resumed run: drop rows it will log again
            with open(path, newline="") as f:
                kept = [row for row in csv.DictReader(f) if int(row["iteration"]) <= keep_until_iteration]

            def rewrite(f):
                writer = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
                writer.writeheader()
                writer.writerows(kept)

            atomic_write(path, rewrite, mode="w")
        new = not path.exists()
        self._file = open(path, "a", newline="")
        self._writer = csv.DictWriter(self._file, fieldnames=columns, extrasaction="ignore")
        if new:
            self._writer.writeheader()

    def log(self, row: dict[str, float]) -> None:
        self._writer.writerow({k: ("" if v is None else v) for k, v in row.items()})
        self._file.flush()
        if self.logger is not None:  # one call a row: W&B and MLflow take it as one history row / batch
            self.logger.log_metrics({key: value for key, value in row.items()
                                     if key not in ("iteration", "frames") and value is not None},
                                    step=int(row["frames"]))

    def close(self) -> None:  # the tracker stays open for the final returns (rlpipe/trackers.py closes it)
        self._file.close()


def read_metrics(path: Path) -> list[dict[str, float | None]]:
    with open(path, newline="") as f:
        return [{k: (float(v) if v != "" else None) for k, v in row.items()} for row in csv.DictReader(f)]


def plot_curve(metrics_csv: Path, png: Path, *, title: str, ylim: list[float] | None, baseline: float | None) -> None:
    """Average eval return vs iteration, as the tutorial plots it, with the random policy as a line."""
    plot_curves({"greedy policy": metrics_csv}, png, title=title, ylim=ylim, baseline=baseline)


def x_label(x: str, env: Any = None) -> str:
    """The curve's x axis: a trainer frame is one env step, which for Atari (`env.atari`) is one agent
    step of `frame_skip` emulator frames, the unit CleanRL's `total_timesteps` counts."""
    if x == "iteration":
        return "Iterations"
    if env is None:
        return "Frames"
    from rlpipe.envs import family_of

    return family_of(env).frames_label(env)


def plot_curves(curves: dict[str, Path], png: Path, *, title: str, ylim: list[float] | None = None,
                baseline: float | None = None, x: str = "iteration", band: str | None = None,
                xlabel: str | None = None) -> None:
    """One line of eval return per metrics CSV (a run, or each run of a sweep) against `x`
    (iteration or frames). `band` (a label): the curves are one run's members, logged at the same
    iterations; drawn as their mean with a band from the lowest to the highest, members faint."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.2))
    columns = []
    for label, metrics_csv in curves.items():
        rows = [r for r in read_metrics(metrics_csv) if r["eval_return_mean"] is not None]
        columns.append(([r[x] for r in rows], [r["eval_return_mean"] for r in rows]))
        if band is None:
            ax.plot(*columns[-1], label=label)
        else:
            ax.plot(*columns[-1], color="grey", alpha=0.3, linewidth=0.8)
    if band is not None:
        length = min(len(c[1]) for c in columns)
        ys = [[c[1][i] for c in columns] for i in range(length)]
        xs = columns[0][0][:length]
        (line,) = ax.plot(xs, [sum(y) / len(y) for y in ys], label=f"{band}: mean of {len(columns)}")
        ax.fill_between(xs, [min(y) for y in ys], [max(y) for y in ys], color=line.get_color(), alpha=0.25,
                        label="lowest to highest member")
    if baseline is not None and math.isfinite(baseline):
        ax.axhline(baseline, color="grey", linestyle="--", label="random policy")
    ax.set(xlabel=xlabel or x_label(x), ylabel="Average Return", title=title)
    if ylim:
        ax.set_ylim(*ylim)
    ax.grid(True)
    ax.legend(loc="lower right", fontsize="small" if len(curves) > 4 else None)
    fig.tight_layout()
    atomic_write(png, lambda f: fig.savefig(f, format="png", dpi=100))
    plt.close(fig)

"""Runs saved by older builds still resume and evaluate, to the same numbers those builds gave:
tests/fixtures/pre_split/ (written before the trainer was split into modules) and
tests/fixtures/pre_packages/ (written before the algorithms and env families became packages)."""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from conftest import ROOT
from rlpipe.run_outputs import read_metrics

FIXTURES = {"a2c": "pre_split", "dqn_k2": "pre_split", "sac_k2": "pre_packages", "ppo": "pre_packages"}
RATES = ("wall_time_s", "iterations_per_s")

sys.path.insert(0, str(ROOT / "src"))
from evaluate import evaluate  # noqa: E402


def _copy(name: str, tmp_path: Path) -> Path:
    run = tmp_path / name
    shutil.copytree(ROOT / "tests" / "fixtures" / FIXTURES[name] / name, run)
    return run


@pytest.mark.parametrize(("run", "checkpoint"), [("a2c", "latest"), ("a2c", "validated"), ("dqn_k2/seed_1", "best"),
                                                 ("sac_k2/seed_1", "latest"), ("sac_k2/seed_1", "best"),
                                                 ("ppo", "latest"), ("ppo", "best")])
def test_an_old_run_evaluates_as_its_own_build_evaluated_it(tmp_path, run, checkpoint):
    run_dir = _copy(run.split("/")[0], tmp_path) / Path(*run.split("/")[1:])
    expected = {"latest": "eval_trained_iter_00000040.json", "best": "eval_trained_best_policy.json"}.get(checkpoint)
    report = evaluate(OmegaConf.create({"run": str(run_dir), "pretrained": None, "checkpoint": checkpoint,
                                        "policy": "trained", "episodes": 3, "seed": None, "video": False,
                                        "video_episodes": 1, "out": str(tmp_path / "eval")}))
    if expected is None:  # no report of its build's for it: its summary's validated return, same episodes
        summary = json.loads((run_dir / "summary.json").read_text())
        assert report["checkpoint_iteration"] == summary["validated_iteration"]
        return
    old = json.loads((run_dir / expected).read_text())
    for key in ("returns", "lengths", "episode_seeds", "checkpoint_iteration", "mean", "std"):
        assert report[key] == old[key], key


@pytest.mark.parametrize("name", ["a2c", "dqn_k2", "sac_k2", "ppo"])
def test_an_old_checkpoint_resumes_to_the_rows_and_returns_its_own_build_gave(tmp_path, name):
    """Resumed from its iteration-20 checkpoint, the old run logs iterations 21-40 as its build logged
    them (its columns; columns added since are new) and ends with the same final returns."""
    from rlpipe.config import saved_config
    from rlpipe.trainer import train

    run = _copy(name, tmp_path)
    members = sorted(run.glob("seed_*")) or [run]
    old_rows = {m.name: read_metrics(m / "metrics.csv") for m in members}
    old_summaries = {m.name: json.loads((m / "summary.json").read_text()) for m in members}
    (run / "checkpoints" / "iter_00000040.pt").unlink()  # as if it had been stopped after iteration 20
    for m in members:
        for done in ("summary.json", "best_policy.pt", "validated_policy.pt"):
            (m / done).unlink()
    train(saved_config(run / "config.yaml"), run, resume=True)
    for m in members:
        rows = read_metrics(m / "metrics.csv")
        assert len(rows) == len(old_rows[m.name])
        for new, old in zip(rows, old_rows[m.name], strict=True):
            assert {k: new[k] for k in old if k not in RATES} == {k: v for k, v in old.items() if k not in RATES}
            terms = [k for k in new if k.startswith("loss_") and new[k] is not None]
            if terms:  # the new columns add up to the old one
                assert sum(new[k] for k in terms) == pytest.approx(old["loss"], rel=1e-5)
        summary = json.loads((m / "summary.json").read_text())
        for key in ("final_return_mean", "last_policy_return", "best_eval_policy_return", "best_eval_iteration",
                    "validated_policy_return", "validated_iteration", "iterations", "frames"):
            before, now = old_summaries[m.name][key], summary[key]
            if isinstance(before, dict):  # a report of the final returns: what this build adds is new (p5)
                now = {k: now[k] for k in before}
            assert now == before, key


def test_plot_and_report_read_old_runs(tmp_path):
    """Their metrics.csv has the summed `loss` alone (no per-term columns): the tools still draw them."""
    import subprocess

    run = _copy("dqn_k2", tmp_path)
    for script, args in (("plot.py", [f"run={run}"]), ("report.py", [str(run)])):
        proc = subprocess.run([sys.executable, str(ROOT / "src" / script), *args], cwd=tmp_path, capture_output=True,
                              text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr[-2000:]
    assert (run / "training_curves.png").is_file() and (run / "report" / "curves.png").is_file()
    assert "| 2 |" in (run / "report" / "report.md").read_text()  # one row over its two members


def test_a_several_seed_run_as_a_whole_is_refused_in_one_line_naming_a_member(tmp_path):
    import subprocess

    run = _copy("dqn_k2", tmp_path)
    proc = subprocess.run([sys.executable, str(ROOT / "src" / "evaluate.py"), f"run={run}", "episodes=2"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [f"evaluate: {run} trained 2 members together: evaluate one of them, "
                                                f"run={run}/seed_0 (seeds 0, 1)"]

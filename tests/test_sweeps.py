"""Sweeps: parallel local jobs (joblib) and the multi-seed report (searches: test_search.py)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from omegaconf import OmegaConf

from conftest import ROOT, run_train

TINY = ["trainer.iterations=100", "trainer.eval_every=50", "trainer.log_every=50", "trainer.checkpoint_every=100",
        "trainer.eval_episodes=2", "trainer.final_eval_episodes=2", "trainer.compile=false",
        "trainer.progress_bar=false", "algo.init_random_frames=200", "algo.buffer_size=5000"]


def test_joblib_launcher_runs_two_jobs_in_parallel(tmp_path):
    result = run_train(["-m", "seed=0,1", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", *TINY,
                        f"hydra.sweep.dir={tmp_path}/sweep"], cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "Joblib.Parallel(n_jobs=2" in result.stdout + result.stderr
    seeds = [json.loads((tmp_path / "sweep" / job / "summary.json").read_text())["seed"] for job in ("0", "1")]
    assert seeds == [0, 1]


def _fake_run(path, overrides, final_return, frames=1000, wall=60.0):
    (path / ".hydra").mkdir(parents=True)
    (path / ".hydra" / "overrides.yaml").write_text(OmegaConf.to_yaml(OmegaConf.create(overrides)))
    (path / "summary.json").write_text(json.dumps({"final_return_mean": final_return, "frames": frames,
                                                   "wall_time_s": wall}))
    rows = ["iteration,frames,loss,epsilon,eval_return_mean,eval_return_std,wall_time_s,iterations_per_s",
            f"0,0,,,{final_return - 10},0,0,", f"10,{frames},,,{final_return},0,1,"]
    (path / "metrics.csv").write_text("\n".join(rows) + "\n")


def test_report_on_a_sweep_with_known_numbers(tmp_path):
    returns = {"algo.lr=0.001": [1.0, 2.0, 3.0, 10.0], "algo.lr=0.0005": [-5.0, -5.0]}
    job = 0
    for config, values in returns.items():
        for seed, value in enumerate(values):
            _fake_run(tmp_path / str(job), [f"seed={seed}", config], value)
            job += 1
    proc = subprocess.run([sys.executable, str(ROOT / "src" / "report.py"), str(tmp_path)], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    rows = {line.split("|")[1].strip(): [c.strip() for c in line.split("|")[2:-1]]
            for line in (tmp_path / "report" / "report.md").read_text().split("\n\n")[1].splitlines()[2:]}
    seeds, mean, median, iqm, ci, frames, _ = rows["algo.lr=0.001"]
    assert (seeds, mean, median, iqm, frames) == ("4", "4.0", "2.5", "2.5", "1,000")  # IQM: mean of 2 and 3
    lo, hi = (float(v) for v in ci.strip("[]").split(","))  # the IQM's stratified bootstrap
    assert 1.0 <= lo < 2.5 < hi <= 10.0
    assert rows["algo.lr=0.0005"][:5] == ["2", "-5.0", "-5.0", "-5.0", "[-5.0, -5.0]"]
    assert (tmp_path / "report" / "curves.png").stat().st_size > 10_000
    assert (tmp_path / "report" / "profile.png").stat().st_size > 10_000
    # every run of lr=0.001 beats every run of lr=0.0005: P(X > Y) = 1
    assert "| algo.lr=0.0005 | algo.lr=0.001 | 0.00 |" in (tmp_path / "report" / "report.md").read_text()


def test_report_without_runs_is_one_line(tmp_path):
    proc = subprocess.run([sys.executable, str(ROOT / "src" / "report.py"), str(tmp_path)], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 1 and proc.stderr.strip() == f"report: no finished run (summary.json) under {tmp_path}"


pytestmark = pytest.mark.filterwarnings("ignore")

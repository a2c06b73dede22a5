"""Experiment trackers (rlpipe/trackers.py), through the real libraries in their local modes: MLflow
on a sqlite store, read back with MlflowClient; W&B offline, read back from its run folder. Each
checks that the tracker holds what metrics.csv and summary.json hold, per member, and that a
resumed run logs on into the same tracker runs."""

from __future__ import annotations

import json
import logging
import os
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ROOT, SMALL, compose_config, run_train
from rlpipe.run_outputs import read_metrics
from rlpipe.trainer import train

pytest.importorskip("mlflow")
pytest.importorskip("wandb")

TWO = [*SMALL, "num_seeds=2", "trainer.checkpoint_every=200"]


def csv_column(member_dir: Path, key: str) -> list[tuple[int, float]]:
    return [(int(r["frames"]), r[key]) for r in read_metrics(member_dir / "metrics.csv") if r[key] is not None]


def mlflow_runs(db: Path):
    from mlflow import MlflowClient

    client = MlflowClient(f"sqlite:///{db}")
    runs = client.search_runs([client.get_experiment_by_name("rlpipe").experiment_id])
    parents = [r for r in runs if "mlflow.parentRunId" not in r.data.tags]
    children = {r.info.run_name: r for r in runs if "mlflow.parentRunId" in r.data.tags}
    return client, parents, children


def history(client, run, key: str) -> list[tuple[int, float]]:
    return sorted((m.step, m.value) for m in client.get_metric_history(run.info.run_id, key))


def test_mlflow_holds_each_members_config_metrics_final_returns_and_video(tmp_path):
    db = tmp_path / "mlflow.db"
    cfg = compose_config([*TWO, "logger=mlflow", f"logger.backend.tracking_uri=sqlite:///{db}",
                          "trainer.video_every=300"])
    run_dir = tmp_path / "run"
    train(cfg, run_dir)

    client, parents, children = mlflow_runs(db)
    assert len(parents) == 1 and parents[0].info.run_name == str(run_dir)
    assert sorted(children) == [f"{run_dir}/seed_0", f"{run_dir}/seed_1"]
    for seed in (0, 1):
        run, member = children[f"{run_dir}/seed_{seed}"], run_dir / f"seed_{seed}"
        assert run.info.status == "FINISHED"
        assert run.data.tags["mlflow.parentRunId"] == parents[0].info.run_id
        assert run.data.params["algo.lr"] == str(cfg.algo.lr)
        assert run.data.params["member_seed"] == str(seed)
        assert run.data.params["versions.torchrl"]
        for key in ("eval_return_mean", "loss", "epsilon"):  # every column, as metrics.csv has it
            assert history(client, run, key) == csv_column(member, key), key
        summary = json.loads((member / "summary.json").read_text())
        assert run.data.metrics["final_return_mean"] == pytest.approx(summary["final_return_mean"])
    videos = client.list_artifacts(children[f"{run_dir}/seed_0"].info.run_id, "videos")
    assert len(videos) == 1  # trainer.video_every records member 0
    assert [f.path for f in client.list_artifacts(children[f"{run_dir}/seed_0"].info.run_id, videos[0].path)] == \
        [f"{videos[0].path}/{p.name}" for p in (run_dir / "seed_0" / "videos").rglob("*.mp4")]


def test_a_resumed_run_logs_on_into_the_same_mlflow_runs(tmp_path):
    db = tmp_path / "mlflow.db"
    cfg = compose_config([*TWO, "logger=mlflow", f"logger.backend.tracking_uri=sqlite:///{db}"])
    run_dir = tmp_path / "run"
    train(cfg, run_dir)
    _, _, before = mlflow_runs(db)
    # As if killed after the checkpoint at iteration 200 (test_resume.py does the same).
    (run_dir / "checkpoints" / "iter_00000300.pt").unlink()
    train(cfg, run_dir, resume=True)

    client, parents, after = mlflow_runs(db)
    assert len(parents) == 1 and parents[0].info.status == "FINISHED"
    assert {name: r.info.run_id for name, r in after.items()} == {name: r.info.run_id for name, r in before.items()}
    for seed in (0, 1):
        logged = history(client, after[f"{run_dir}/seed_{seed}"], "eval_return_mean")
        # The rows after the checkpoint were sent twice, with the same values (resume is exact).
        assert sorted(set(logged)) == csv_column(run_dir / f"seed_{seed}", "eval_return_mean")
        assert len({step for step, _ in logged}) == len(set(logged))


def test_mlflow_runs_stop_at_max_member_runs(tmp_path, caplog):
    db = tmp_path / "mlflow.db"
    cfg = compose_config([*TWO, "logger=mlflow", f"logger.backend.tracking_uri=sqlite:///{db}",
                          "logger.max_member_runs=1"])
    with caplog.at_level(logging.INFO, logger="rlpipe.run"):
        train(cfg, tmp_path / "run")
    _, _, children = mlflow_runs(db)
    assert sorted(children) == [f"{tmp_path / 'run'}/seed_0"]
    assert "tracker runs for the first 1 of 2 members" in caplog.text
    assert read_metrics(tmp_path / "run" / "seed_1" / "metrics.csv")  # its own record is whole


def test_wandb_offline_run_holds_each_members_config_and_history_and_resume_keeps_its_id(tmp_path, monkeypatch):
    from wandb_offline import offline_runs

    monkeypatch.setenv("WANDB_MODE", "offline")
    cfg = compose_config([*TWO, "logger=wandb", "trainer.video_every=300"])
    run_dir = tmp_path / "run"
    train(cfg, run_dir)
    (run_dir / "checkpoints" / "iter_00000300.pt").unlink()
    train(cfg, run_dir, resume=True)

    ids = set()
    for seed in (0, 1):
        member = run_dir / f"seed_{seed}"
        first, resumed = offline_runs(member)
        assert first["id"] == resumed["id"]  # the checkpoint kept the run id
        ids.add(first["id"])
        assert first["group"] == str(run_dir) and first["name"] == f"{run_dir}/seed_{seed}"
        assert first["config"]["algo.lr"] == cfg.algo.lr and first["config"]["member_seed"] == seed
        rows = first["history"] + resumed["history"]
        logged = {(r["step"], r["eval_return_mean"]) for r in rows if "eval_return_mean" in r}
        assert sorted(logged) == csv_column(member, "eval_return_mean")
        summary = json.loads((member / "summary.json").read_text())
        assert [r["final_return_mean"] for r in rows if "final_return_mean" in r][-1] == \
            pytest.approx(summary["final_return_mean"])
        # W&B's history holds a media entry as nested keys (video/_type, video/path, ...); the file is
        # copied into the run folder's files/media/.
        videos = [r["video/_type"] for r in first["history"] if "video/_type" in r]
        assert videos == (["video-file"] if seed == 0 else [])  # member 0 is filmed
        first_folder = sorted(member.glob("wandb/offline-run-*"))[0]
        assert len(list(first_folder.glob("files/media/videos/*.mp4"))) == (1 if seed == 0 else 0)
    assert len(ids) == 2  # a run per member


def test_a_tracker_that_is_not_installed_is_one_line_naming_the_extra(tmp_path):
    """wandb made unimportable for the child process, as on a machine without the `track` extra."""
    blocker = tmp_path / "site"
    (blocker / "wandb").mkdir(parents=True)
    (blocker / "wandb" / "__init__.py").write_text("raise ImportError('No module named wandb')\n")
    env = dict(os.environ, PYTHONPATH=f"{blocker}{os.pathsep}{os.environ.get('PYTHONPATH', '')}",
               PYTHONWARNINGS="ignore")
    proc = subprocess.run([sys.executable, str(ROOT / "src" / "train.py"), *SMALL, "logger=wandb",
                           f"hydra.run.dir={tmp_path / 'run'}"], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert proc.stderr.strip().splitlines() == \
        ["config error: logger=wandb needs wandb, which is not installed: pip install 'rlpipe[track]'"]
    assert not (tmp_path / "run" / "metrics.csv").exists()


@pytest.mark.parametrize("value", ["0", "-3"])
def test_max_member_runs_below_one_is_refused(tmp_path, value):
    proc = run_train([*SMALL, "logger=mlflow", f"logger.max_member_runs={value}",
                      f"hydra.run.dir={tmp_path / 'run'}"], cwd=tmp_path, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == \
        [f"config error: logger.max_member_runs={value} is out of range: it must be an integer >= 1"]

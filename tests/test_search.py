"""Hyperparameter searches (src/search.py): a persistent Optuna 5 study whose trials train several
seeds, prune on the trainer's evaluations, survive a kill, share the study across processes, and
refuse bad input in one line."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time

import optuna
import pytest

from conftest import ROOT, SMALL, compose_config
from rlpipe.errors import TrainingStopped
from rlpipe.run_outputs import read_metrics
from rlpipe.search import STUDY_FILE
from rlpipe.statistics import iqm
from rlpipe.trainer import train

TINY = ["trainer.iterations=60", "trainer.eval_every=20", "trainer.log_every=20", "trainer.checkpoint_every=20",
        "trainer.eval_episodes=2", "trainer.final_eval_episodes=2", "trainer.compile=false",
        "algo.init_random_frames=40", "algo.buffer_size=2000", "algo.batch_size=32", "num_seeds=2",
        "search.pruner.warmup_evaluations=1", "search.pruner.startup_trials=1"]


def search(args: list[str], cwd, timeout: int = 600, wait: bool = True):
    cmd = [sys.executable, str(ROOT / "src" / "search.py"), "experiment=mountaincar_dqn_optuna", *TINY, *args]
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    if not wait:
        return subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)


def _study(directory):
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    storage = JournalStorage(JournalFileBackend(str(directory / STUDY_FILE)))
    return optuna.load_study(study_name="mountaincar_dqn", storage=storage)


def test_on_evaluate_stops_a_run_cleanly_at_that_evaluation(tmp_path):
    seen = []

    def stop_at_40(iteration, means):
        seen.append((iteration, len(means)))
        return iteration >= 40

    cfg = compose_config([*SMALL, "trainer.iterations=100", "trainer.eval_every=20", "trainer.log_every=20",
                          "num_seeds=2"])
    with pytest.raises(TrainingStopped, match="iteration 40"):
        train(cfg, tmp_path / "run", on_evaluate=stop_at_40)
    assert seen == [(0, 2), (20, 2), (40, 2)]
    assert (tmp_path / "run" / "checkpoints" / "iter_00000040.pt").exists()
    assert read_metrics(tmp_path / "run" / "seed_0" / "metrics.csv")[-1]["iteration"] == 40


def test_a_search_scores_the_members_and_leaves_its_results(tmp_path):
    result = search(["search.n_trials=3", "search.objective=iqm", f"search.dir={tmp_path}/s"], cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    directory = tmp_path / "s"
    for name in ("trials.csv", "best_config.yaml", "history.png", "parallel_coordinate.png", "importances.json",
                 STUDY_FILE):
        assert (directory / name).is_file(), name
    study = _study(directory)
    complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    assert len(study.trials) == 3 and complete
    for t in complete:  # the objective is the IQM of the trial's members' final returns
        members = json.loads((directory / t.user_attrs["run_dir"] / "run_summary.json").read_text())["members"]
        assert len(members) == 2 and t.value == pytest.approx(iqm(list(members.values())))
    best = study.best_trial
    text = (directory / "best_config.yaml").read_text()
    assert text.startswith("# @package _global_") and f"{best.params['algo.lr']}" in text
    with open(directory / "trials.csv") as f:
        assert len(list(csv.DictReader(f))) == 3


def test_a_killed_search_resumes_keeping_its_finished_trials(tmp_path):
    directory = tmp_path / "s"
    proc = search(["search.n_trials=4", f"search.dir={directory}"], cwd=tmp_path, wait=False)
    deadline = time.time() + 500
    while time.time() < deadline:  # kill -9 once two trials have finished
        time.sleep(1)
        if (directory / STUDY_FILE).exists() and sum(t.state.is_finished() for t in _study(directory).trials) >= 2:
            break
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    before = {t.number: (t.params, t.value) for t in _study(directory).trials if t.state.is_finished()}
    assert len(before) >= 2
    refused = search(["search.n_trials=4", f"search.dir={directory}"], cwd=tmp_path)
    assert refused.returncode == 2 and "search.resume=true" in refused.stderr
    resumed = search(["search.n_trials=4", f"search.dir={directory}", "search.resume=true"], cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    study = _study(directory)
    done = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)
    assert len([t for t in study.trials if t.state in done]) == 4
    for number, (params, value) in before.items():  # kept, not re-run
        assert (study.trials[number].params, study.trials[number].value) == (params, value)
    params = [tuple(sorted(t.params.items())) for t in study.trials if t.state in done]
    assert len(set(params)) == len(params)  # the resumed sampler draws new parameters, not the first trials' again


def test_a_sigterm_stops_every_trial_process_and_a_resume_reruns_the_interrupted_trials(tmp_path):
    directory = tmp_path / "s"
    proc = search(["search.n_trials=4", "search.n_jobs=2", "trainer.iterations=3000", f"search.dir={directory}"],
                  cwd=tmp_path, wait=False)
    deadline = time.time() + 300
    while time.time() < deadline:  # SIGTERM to the search process alone, once both trials are training
        time.sleep(1)
        if (directory / STUDY_FILE).exists() and sum(t.user_attrs.get("iterations", 0) >= 40
                                                     for t in _study(directory).trials) >= 2:
            break
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGTERM and "search.resume=true" in err, err[-2000:]
    assert "Traceback" not in err, err[-3000:]
    trials = _study(directory).trials
    assert not [t.number for t in trials if t.state == optuna.trial.TrialState.RUNNING]  # no process left training
    interrupted = {t.number: t.params for t in trials if t.user_attrs.get("interrupted")}
    assert len(interrupted) == 2
    finished = sum(t.state.is_finished() and not t.user_attrs.get("interrupted") for t in trials)
    resumed = search([f"search.n_trials={finished + 2}", f"search.dir={directory}", "search.resume=true"],
                     cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    rerun = {t.user_attrs.get("requeued_from"): t for t in _study(directory).trials}
    for number, params in interrupted.items():
        assert rerun[number].params == params and rerun[number].state.is_finished()


@pytest.mark.xdist_group("ray")  # with test_ray.py's: one local Ray at a time
def test_the_ray_backend_runs_the_same_search_on_a_local_ray(tmp_path):
    result = search(["search.n_trials=2", "search.backend=ray", f"search.dir={tmp_path}/s"], cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    out = json.loads((tmp_path / "s" / "result.json").read_text())
    assert out["trials"] == 2 and out["complete"] + out["pruned"] == 2
    trials = json.loads((tmp_path / "s" / "ray_trials.json").read_text())
    assert {frozenset(t["params"]) for t in trials} == {frozenset(["algo.lr", "algo.exploration.annealing_steps",
                                                                   "algo.target_update.period",
                                                                   "env.reward_shaping.position_coef",
                                                                   "env.reward_shaping.velocity_coef"])}
    assert (tmp_path / "s" / "best_config.yaml").is_file() == (out["complete"] > 0)


def test_two_trial_processes_share_one_study(tmp_path):
    result = search(["search.n_trials=4", "search.n_jobs=2", f"search.dir={tmp_path}/s"], cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    trials = _study(tmp_path / "s").trials
    assert sum(t.state.is_finished() for t in trials) >= 4 and len({t.number for t in trials}) == len(trials)
    starts = sorted(t.datetime_start for t in trials)
    ends = sorted(t.datetime_complete for t in trials if t.datetime_complete)
    assert starts[1] < ends[0]  # two trials were running at once
    params = [tuple(sorted(t.params.items())) for t in trials]
    assert len(set(params)) == len(params)  # each process samples its own (one seed drew the same twice)


@pytest.mark.parametrize("override,message", [
    ("+search.space.algo.no_such={type: float, low: 0, high: 1}", "algo.no_such is not a key of this config"),
    ("search.space.algo.lr={type: float, low: 0.01, high: 0.001}", "is empty"),
    ("search.space.algo.lr.low=0", "a log range needs low > 0"),
    ("search.dir=/proc/no_such_dir", "cannot write the search's storage"),
    ("search.objective=median", "search.objective=median is not one of mean, iqm"),
])
def test_bad_search_input_is_one_line(tmp_path, override, message):
    result = search([override], cwd=tmp_path, timeout=120)
    assert result.returncode == 2 and message in result.stderr, result.stderr[-2000:]
    assert "Traceback" not in result.stderr

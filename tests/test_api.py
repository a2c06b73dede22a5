"""The Python API (rlpipe/api.py, docs/guide/python-api.md): `rlpipe.train` writes what a CLI run
writes and raises the CLI's errors; `rlpipe.load_agent(...).act` in a plain Gymnasium loop plays
the episodes the pipeline's evaluation plays; `rlpipe.evaluate` is src/evaluate.py's evaluation."""

from __future__ import annotations

import contextlib
import inspect
import json
import logging
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from hydra import compose as hydra_compose
from omegaconf import OmegaConf

import rlpipe
from conftest import CONF, ROOT, compose_config
from rlpipe.api import compose, run_dir_and_task
from rlpipe.errors import AgentLoadError, ConfigError
from rlpipe.run_directory import load_checkpoint
from rlpipe.run_outputs import RUN_LOG, read_metrics

# A recurrent A2C run that trains, evaluates and checkpoints in seconds (tests/test_members.py's A2C_SMALL).
GRU = ("algo=a2c env=cartpole algo.actor.network=gru algo.actor.num_cells=[16,8] env.max_episode_steps=50 "
       "env.num_envs=2 algo.num_steps=8 trainer.iterations=20 trainer.eval_every=10 trainer.log_every=5 "
       "trainer.checkpoint_every=10 trainer.eval_episodes=2 trainer.final_eval_episodes=3 "
       "trainer.validation_episodes=3 trainer.compile=false trainer.progress_bar=false")


@pytest.fixture(scope="module")
def gru_run(tmp_path_factory):
    """(working directory, result) of `rlpipe.train(GRU)` run in a fresh working directory."""
    cwd = tmp_path_factory.mktemp("api")
    with contextlib.chdir(cwd):
        return cwd, rlpipe.train(GRU)


def _train_logs() -> list[logging.Handler]:
    return [h for h in RUN_LOG.handlers if getattr(h, "baseFilename", "").endswith("train.log")]


def play(agent, seeds: list[int]) -> tuple[list[float], list[int]]:
    """The docs' plain Gymnasium loop over one episode per seed, each seeded as the evaluation seeds it."""
    returns, lengths = [], []
    for seed in seeds:
        env = agent.make_env(seed=seed)
        obs, _ = env.reset()
        agent.reset()
        total, done, steps = 0.0, False, 0
        while not done:
            obs, reward, terminated, truncated, _ = env.step(agent.act(obs))
            total, steps, done = total + reward, steps + 1, terminated or truncated
        env.close()
        returns.append(total)
        lengths.append(steps)
    return returns, lengths


def test_train_writes_a_cli_runs_outputs_and_returns_its_directory_and_summary(gru_run):
    cwd, result = gru_run
    assert re.fullmatch(r"outputs/\d{4}-\d\d-\d\d/\d\d-\d\d-\d\d-\d{6}", str(result.run_dir))  # hydra.run.dir
    run = cwd / result.run_dir
    assert {"config.yaml", "metrics.csv", "train.log", "summary.json", "best_policy.pt"} <= {
        p.name for p in run.iterdir()}
    assert result.summary == json.loads((run / "summary.json").read_text())
    assert result.summary["iterations"] == 20 and len(read_metrics(run / "metrics.csv")) == 5
    # The config the command line composes from the same overrides, resolved as the CLI saves it.
    assert yaml.safe_load((run / "config.yaml").read_text()) == OmegaConf.to_container(
        compose_config(GRU.split()), resolve=True)
    log = (run / "train.log").read_text()
    assert "training algo=a2c on CartPole-v1" in log and "iteration 20: eval return" in log
    assert f"final greedy return over 3 episodes: {result.summary['final_return_mean']:.1f}" in log
    assert not _train_logs()  # train.log's handler is gone with the run


def test_train_from_a_composed_config_into_a_given_directory(tmp_path):
    mlp = [o for o in GRU.split() if not o.startswith(("algo.actor.", "trainer.iterations", "trainer.eval_every",
                                                         "trainer.log_every", "trainer.checkpoint_every"))]
    cfg = compose_config([*mlp, "trainer.iterations=4", "trainer.eval_every=4", "trainer.log_every=4",
                          "trainer.checkpoint_every=4"])
    result = rlpipe.train(config=cfg, run_dir=tmp_path / "run")
    assert result.run_dir == tmp_path / "run" and result.summary["iterations"] == 4
    assert (tmp_path / "run" / "checkpoints" / "iter_00000004.pt").is_file()
    # hydra.run.dir= picks the directory as on the command line; the run's config has no Hydra node.
    run_dir, task = run_dir_and_task(compose("config", ["hydra.run.dir=runs/a"], hydra_node=True), None)
    assert run_dir == Path("runs/a") and "hydra" not in task


def test_resume_continues_a_run_to_the_numbers_of_the_uninterrupted_one(gru_run, tmp_path):
    cwd, result = gru_run
    cut = tmp_path / "cut"
    shutil.copytree(cwd / result.run_dir, cut)
    (cut / "checkpoints" / "iter_00000020.pt").unlink()  # as if killed after iteration 10's checkpoint
    (cut / "summary.json").unlink()
    resumed = rlpipe.train(resume=cut)
    assert resumed.run_dir == cut and load_checkpoint(cut / "checkpoints" / "iter_00000020.pt")["iteration"] == 20
    drop = ("wall_time_s", "iterations_per_s")
    rows = [[{k: v for k, v in r.items() if k not in drop} for r in read_metrics(d / "metrics.csv")]
            for d in (cwd / result.run_dir, cut)]
    assert rows[0] == rows[1]
    assert resumed.summary["final_return_mean"] == result.summary["final_return_mean"]
    assert "resuming algo=a2c on CartPole-v1" in (cut / "train.log").read_text()
    with pytest.raises(ConfigError, match="give it no overrides"):
        rlpipe.train("seed=3", resume=cut)
    not_a_run = re.escape(f"resume={tmp_path}/none is not a run directory: it has no config.yaml")
    with pytest.raises(ConfigError, match=f"^{not_a_run}$"):
        rlpipe.train(resume=tmp_path / "none")


def test_errors_are_the_clis_one_line_messages_as_exceptions(tmp_path):
    with pytest.raises(ConfigError, match=r"^algo\.lr=-1\.0 is out of range: it must be > 0$"):
        rlpipe.train("algo.lr=-1", run_dir=tmp_path / "bad")
    assert "config error: algo.lr=-1.0 is out of range" in (tmp_path / "bad" / "train.log").read_text()
    with pytest.raises(ConfigError, match=r"^Could not override 'algo\.gama'\..*Key 'gama' not in 'DQNConfig'"):
        rlpipe.train("algo=dqn algo.gama=0.9")
    with pytest.raises(ConfigError) as missing:
        rlpipe.train("algo=foo")
    assert "\n" not in str(missing.value) and "Could not find 'algo/foo'" in str(missing.value)
    assert "Available options in 'algo': a2c," in str(missing.value) and "search path" not in str(missing.value)
    with pytest.raises(ConfigError, match=r"^cannot parse the override 'trainer\.iterations=\[1': no viable"):
        rlpipe.train("trainer.iterations=[1")
    (tmp_path / "a_file").write_text("")
    unwritable = f"cannot write to the run directory {tmp_path}/a_file/run: Not a directory"
    with pytest.raises(ConfigError, match=f"^{re.escape(unwritable)}$"):
        rlpipe.train(run_dir=tmp_path / "a_file" / "run")
    assert not _train_logs()


def test_a_shipped_agent_in_a_gym_loop_scores_as_the_evaluation(tmp_path):
    agent = rlpipe.load_agent(pretrained="dqn_lunarlander")
    assert agent.env_id == "LunarLander-v3" and agent.config.algo.name == "dqn"
    report = rlpipe.evaluate(pretrained="dqn_lunarlander", episodes=3, seed=10, out=tmp_path)
    assert report["episode_seeds"] == [10, 11, 12]
    returns, lengths = play(agent, report["episode_seeds"])
    assert lengths == report["lengths"]
    assert returns == pytest.approx(report["returns"], rel=1e-6)  # the evaluation sums float32 rewards
    obs, _ = agent.make_env().reset(seed=0)
    assert isinstance(agent.act(obs), int)


def test_a_continuous_agent_plays_the_episode_a_one_episode_evaluation_plays(tmp_path):
    """One observation at a time, as an evaluation of one episode acts (evaluated among others, in a
    batch that may round otherwise, this LunarLander episode landed 4 steps earlier: docs/guide/python-api.md)."""
    agent = rlpipe.load_agent(pretrained="ppo_lunarlander_continuous")
    env = agent.make_env()
    obs, _ = env.reset(seed=0)
    action = agent.act(obs)
    assert action.shape == env.action_space.shape == (2,) and action.dtype == env.action_space.dtype
    alone = rlpipe.evaluate(pretrained="ppo_lunarlander_continuous", episodes=1, seed=2, out=tmp_path)
    returns, lengths = play(agent, [2])
    assert lengths == alone["lengths"] and returns == pytest.approx(alone["returns"], rel=1e-6)


def test_a_recurrent_agent_resets_and_scores_as_the_evaluation(gru_run, tmp_path):
    cwd, result = gru_run
    run = cwd / result.run_dir
    agent = rlpipe.load_agent(run=run)
    report = rlpipe.evaluate(run=run, episodes=3, out=tmp_path)
    returns, lengths = play(agent, report["episode_seeds"])
    assert returns == report["returns"] and lengths == report["lengths"]  # CartPole's rewards are 1s
    # The policy is recurrent, its state carried between steps: reset() is what starts it over.
    env = agent.make_env(seed=report["episode_seeds"][0])
    obs, _ = env.reset()
    agent.reset()
    first = [obs]
    for _ in range(3):
        obs = env.step(agent.act(obs))[0]
        first.append(obs)
    assert agent._td["recurrent_state"].abs().sum() > 0
    agent.reset()
    fresh = rlpipe.load_agent(run=run)
    assert [agent.act(o) for o in first] == [fresh.act(o) for o in first]


def test_evaluate_is_evaluate_pys_evaluation(gru_run, tmp_path):
    from hydra import initialize_config_dir

    sys.path.insert(0, str(ROOT / "src"))
    from evaluate import evaluate as evaluate_py

    cwd, result = gru_run
    run = cwd / result.run_dir
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        defaults = hydra_compose("evaluate")
        cli = hydra_compose("evaluate", [f"run={run}", "episodes=4", "checkpoint=best", f"out={tmp_path}/cli"])
    options = {k: v.default for k, v in inspect.signature(rlpipe.evaluate).parameters.items()}
    assert options == OmegaConf.to_container(defaults)  # the keyword arguments' defaults are evaluate.yaml's
    ours = rlpipe.evaluate(run=run, episodes=4, checkpoint="best", out=tmp_path / "api")
    theirs = evaluate_py(cli)
    assert Path(ours.pop("path")) == tmp_path / "api" / "eval_trained_best_policy.json"
    assert Path(theirs.pop("path")) == tmp_path / "cli" / "eval_trained_best_policy.json"
    assert ours == theirs
    not_a_run = re.escape(f"{tmp_path}/missing is not a run directory: it has no config.yaml")
    with pytest.raises(AgentLoadError, match=f"^{not_a_run}$"):
        rlpipe.evaluate(run=tmp_path / "missing")


def test_the_docs_example_runs(tmp_path, monkeypatch):
    page = (ROOT / "docs" / "guide" / "python-api.md").read_text()
    example = re.search(r"^```python\n(.*?)^```", page, re.DOTALL | re.MULTILINE)[1]
    monkeypatch.chdir(tmp_path)
    exec(compile(example, "docs/guide/python-api.md", "exec"), {})
    assert len(list((tmp_path / "outputs").glob("*/*/summary.json"))) == 1


def test_import_rlpipe_leaves_the_api_unimported():
    code = "import sys, rlpipe; print(sorted(m for m in ('rlpipe.api', 'torch', 'torchrl') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    assert out.stdout.strip() == "[]"
    assert callable(rlpipe.train) and callable(rlpipe.load_agent) and callable(rlpipe.evaluate)

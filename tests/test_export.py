"""Exported policies (src/export.py, rlpipe/deployment.py) play as evaluation does: the ONNX file of a
shipped agent, run by the docs' torch-free example, gives src/evaluate.py's returns; a run's
normalisers are inside the graph; every bad input is one line."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from conftest import ROOT, SMALL, compose_config, run_train
from rlpipe.errors import AgentLoadError

pytest.importorskip("onnxruntime")


def export(**kwargs) -> dict:
    import rlpipe

    return rlpipe.export(**kwargs)


def docs_example() -> str:
    """The Deploy page's example, as a user copies it."""
    page = (ROOT / "docs" / "guide" / "deploy.md").read_text()
    return re.findall(r"```python\n(.*?)```", page, re.S)[-1]


def test_a_shipped_agent_in_onnx_plays_its_evaluation_episodes_without_torch(tmp_path):
    import onnx

    report = export(pretrained="dqn_lunarlander", format="onnx", out=tmp_path / "onnx")
    assert report["passed"] and report["observations"] == 1000 and report["differing_outside_ties"] == 0
    model = onnx.load(report["file"])
    assert not [p for n in model.graph.node for p in n.metadata_props if p.key == "pkg.torch.onnx.stack_trace"]
    meta = {p.key: p.value for p in model.metadata_props}
    assert meta["env_id"] == "LunarLander-v3" and meta["action_space"] == "[batch] discrete(4) int64"
    assert meta["version_torch"] == torch.__version__ and int(meta["opset"]) >= 17
    script = tmp_path / "play_onnx.py"
    script.write_text(docs_example())
    # torch and rlpipe cannot be imported in the process that plays
    blocked = "import sys, runpy; sys.modules.update(torch=None, rlpipe=None); sys.argv = sys.argv[1:]; " \
              "runpy.run_path(sys.argv[0], run_name='__main__')"
    played = subprocess.run([sys.executable, "-c", blocked, str(script), report["file"], "2", "5000"],
                            capture_output=True, text=True, timeout=300, check=True)
    returns = [float(x) for x in played.stdout.split()]
    evaluated = __import__("rlpipe").evaluate(pretrained="dqn_lunarlander", episodes=2, seed=5000, out=tmp_path)
    assert torch.tensor(returns, dtype=torch.float32).tolist() == evaluated["returns"]


def test_a_continuous_agent_in_pt2_takes_any_batch(tmp_path):
    report = export(pretrained="sac_pendulum", format="pt2", out=tmp_path / "pt2")
    assert report["passed"] and report["max_abs_difference"] <= 1e-5
    program = torch.export.load(report["file"]).module()
    for batch in (1, 7):
        action = program(torch.randn(batch, 3))
        assert action.shape == (batch, 1) and action.abs().max() <= 2.0  # Pendulum's torque bounds


@pytest.fixture(scope="module")
def normalised_run(tmp_path_factory) -> Path:
    """A short MountainCar DQN run of two members whose policies read bounds-normalised, then
    statistics-normalised observations."""
    tmp = tmp_path_factory.mktemp("normalised")
    result = run_train([*SMALL, "num_seeds=2", "env.normalize_observations=true", "env.observation_stats_steps=50",
                        f"hydra.run.dir={tmp}/run"], cwd=tmp)
    assert result.returncode == 0, result.stderr[-2000:]
    return tmp / "run"


def test_the_graph_holds_the_runs_normalisers(normalised_run, tmp_path):
    from rlpipe.deployment import deployed_policy, raw_env
    from rlpipe.envs import make_env
    from rlpipe.evaluation import run_episodes
    from rlpipe.observation_stats import policy_transforms
    from rlpipe.saved_agents import load_agent

    saved = load_agent(str(normalised_run / "seed_1"))
    deployed = deployed_policy(saved)
    assert len(deployed.normalisers) == 2  # bounds, then the measured statistics
    seeds = [700, 701, 702]
    pipeline = make_env(saved.cfg.env, train=False, seed=seeds, num_envs=1, policy_transforms=policy_transforms(
        saved.agent))
    raw = raw_env(saved.cfg, seeds)

    def act(td):
        td["action"] = deployed(td["observation"])
        return td

    steps = saved.cfg.env.max_episode_steps
    with torch.no_grad():
        want = run_episodes(pipeline, saved.agent.policy, steps, seeds)["returns"]
        got = run_episodes(raw, act, steps, seeds)["returns"]
    assert got.tolist() == want.tolist()
    report = export(run=normalised_run, member=1, format="onnx")
    assert report["passed"] and Path(report["file"]).parent == normalised_run / "seed_1" / "export" / "onnx"


def test_all_members_export_as_a_leading_dimension(normalised_run, tmp_path):
    report = export(run=normalised_run, member="all", format="pt2", out=tmp_path / "all")
    assert report["passed"] and report["members"] == 2 and report["metadata"]["members"] == "2"
    program = torch.export.load(report["file"]).module()
    assert program(torch.rand(2, 5, 2) * 2 - 1).shape == (2, 5)  # [members, batch] actions


def test_bad_input_is_one_line(normalised_run, tmp_path):
    with pytest.raises(AgentLoadError, match="format='tflite': use onnx, pt2, aoti"):
        export(pretrained="sac_pendulum", format="tflite")
    with pytest.raises(AgentLoadError, match=r"member=7 is not in .*\(its members: 0, 1; or member=all\)"):
        export(run=normalised_run, member=7)
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "keep.txt").write_text("mine")
    with pytest.raises(AgentLoadError, match="exists and is not empty: pass overwrite=true"):
        export(pretrained="sac_pendulum", out=tmp_path / "full")
    empty = tmp_path / "no_checkpoint"
    empty.mkdir()
    (empty / "config.yaml").write_text((normalised_run / "config.yaml").read_text())
    with pytest.raises(AgentLoadError, match="has no checkpoint yet"):
        export(run=empty)
    cli = subprocess.run([sys.executable, str(ROOT / "src" / "export.py"), "pretrained=sac_pendulum", "format=x"],
                         capture_output=True, text=True, timeout=120)
    assert cli.returncode == 2 and cli.stderr.strip() == "export: format='x': use onnx, pt2, aoti"


def test_the_benchmark_plays_a_continuous_agent_without_torch(tmp_path):
    """benchmarks/export_shipped.py's short mode: sac_pendulum in both formats, its ONNX file played
    by onnxruntime alone beside src/evaluate.py on the same two seeds."""
    import json

    subprocess.run([sys.executable, str(ROOT / "benchmarks" / "export_shipped.py"), "--agents", "sac_pendulum",
                    "--episodes", "2", "--out", str(tmp_path)], capture_output=True, text=True, timeout=600, check=True)
    row = json.loads((tmp_path / "sac_pendulum.json").read_text())
    assert all(check["passed"] for check in row["data"]["checks"].values())
    played, evaluated = row["data"]["onnx_returns"], row["data"]["evaluate_returns"]
    assert len(played) == 2 and max(abs(a - b) for a, b in zip(played, evaluated, strict=True)) < 0.01


@pytest.mark.parametrize("algo, overrides, refused", [
    ("dqn", ["algo.distributional.enabled=true", "algo.double_dqn=true", "algo.q_network.noisy=true",
             "algo.n_steps=1"], None),
    ("a2c", ["algo.actor.network=gru", "algo.actor.num_cells=[16]"], "a recurrent actor's state"),
], ids=["c51_noisy", "recurrent"])
def test_c51_with_noisy_layers_exports_and_a_recurrent_actor_is_refused(tmp_path, algo, overrides, refused):
    """C51's greedy action is the argmax of its expected values, noisy layers play their means
    (DETERMINISTIC), as evaluation plays them; a recurrent actor's state is refused in one line."""
    from rlpipe.trainer import train

    cfg = compose_config([f"algo={algo}", "env=cartpole", "trainer.iterations=20", "trainer.eval_every=10",
                          "trainer.log_every=10", "trainer.eval_episodes=1", "trainer.final_eval_episodes=1",
                          "trainer.validation_episodes=1", "trainer.compile=false", "trainer.progress_bar=false",
                          *(["algo.init_random_frames=64"] if algo == "dqn" else []), *overrides])
    train(cfg, tmp_path / "run")
    if refused is None:
        report = export(run=tmp_path / "run", format="onnx")
        assert report["passed"] and report["observations"] == 1000
    else:
        with pytest.raises(AgentLoadError, match=refused):
            export(run=tmp_path / "run", format="onnx")

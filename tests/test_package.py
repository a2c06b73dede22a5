"""Sharing (src/package.py, rlpipe/sharing.py, docs/guide/sharing.md): a model folder whose card's
metadata gives back the env, the algorithm and eval.json's mean reward, whose model.safetensors
loads through `rlpipe.load_agent` and acts as its source agent; the shipped agents' cards; bad
input stops with one line."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import torch
import yaml
from huggingface_hub import ModelCard, metadata_load
from huggingface_hub.repocard_data import model_index_to_eval_results
from safetensors import safe_open
from safetensors.torch import load_file

import rlpipe
from conftest import ROOT, run_train
from rlpipe.api import compose
from rlpipe.errors import AgentLoadError, ConfigError
from rlpipe.run_directory import load_checkpoint
from rlpipe.saved_agents import PRETRAINED_DIR, pretrained_names
from rlpipe.sharing import package

# Two members of an A2C CartPole recipe with observation statistics, trained in seconds.
TINY = ["algo=a2c", "env=cartpole", "trainer.iterations=20", "trainer.eval_every=10", "trainer.log_every=5",
        "trainer.checkpoint_every=10", "trainer.eval_episodes=2", "trainer.final_eval_episodes=3",
        "trainer.validation_episodes=3", "trainer.compile=false", "trainer.progress_bar=false", "algo.num_steps=8",
        "env.num_envs=2", "env.max_episode_steps=50", "env.observation_stats_steps=20", "num_seeds=2"]


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    """A CLI run (so it recorded its overrides in .hydra/) of two members, seeds 0 and 1."""
    tmp = tmp_path_factory.mktemp("share")
    result = run_train([*TINY, f"hydra.run.dir={tmp}/run"], cwd=tmp)
    assert result.returncode == 0, result.stderr[-2000:]
    return tmp / "run"


@pytest.fixture(scope="module")
def member_folder(run) -> dict:
    """Member seed 1 packaged with 3 evaluation episodes and a GIF, into <member>/hub."""
    return package(compose("package", [f"run={run / 'seed_1'}", "episodes=3"]))


def _eval_result(card_path: Path):
    """(model name, the one EvalResult) of a card's model-index, parsed by huggingface_hub."""
    name, results = model_index_to_eval_results(metadata_load(card_path)["model-index"])
    assert len(results) == 1
    return name, results[0]


def _config_block(card: ModelCard) -> dict:
    return yaml.safe_load(card.text.split("## Config", 1)[1].split("```yaml\n", 1)[1].split("```", 1)[0])


def test_the_card_gives_back_the_env_the_algorithm_and_eval_jsons_mean_reward(member_folder, run):
    out = member_folder["out"]
    assert out == run / "seed_1" / "hub"
    assert sorted(p.name for p in out.iterdir()) == ["README.md", "config.yaml", "eval.json", "model.onnx",
                                                      "model.safetensors", "onnx_check.json", "replay.gif"]
    assert json.loads((out / "onnx_check.json").read_text())["passed"]  # src/export.py's check of model.onnx
    assert "onnxruntime.InferenceSession(\"model.onnx\")" in (out / "README.md").read_text()
    report = json.loads((out / "eval.json").read_text())
    assert report["episode_seeds"] == [3, 4, 5] and len(report["returns"]) == 3  # member seed 1 + the test offset
    assert report["checkpoint"] == "validated_policy.pt"  # what trainer.final_policy=validated reports
    card = ModelCard.load(out / "README.md")
    assert card.data.library_name == "rlpipe"
    assert {"reinforcement-learning", "CartPole-v1", "a2c"} <= set(card.data.tags)
    name, result = _eval_result(out / "README.md")
    assert name == "A2C" and result.task_type == "reinforcement-learning"
    assert result.dataset_type == result.dataset_name == "CartPole-v1"
    assert result.metric_type == "mean_reward"
    mean, std = (float(x) for x in result.metric_value.split(" +/- "))
    assert (mean, std) == (round(report["mean"], 2), round(report["std"], 2))
    assert "![A2C on CartPole-v1](replay.gif)" in card.text and report["video"]["path"] == "replay.gif"


def test_the_card_gives_the_runs_recorded_command_and_its_config(member_folder, run):
    card = ModelCard.load(member_folder["out"] / "README.md")
    recorded = yaml.safe_load((run / ".hydra" / "overrides.yaml").read_text())
    command = "python src/train.py " + " ".join(recorded)
    assert member_folder["command"] == command and f"```bash\n{command}\n```" in card.text
    assert "this agent is member seed 1" in card.text
    assert "it gives the run's config on every key that config holds" in card.text
    assert _config_block(card) == yaml.safe_load((member_folder["out"] / "config.yaml").read_text())


def test_the_model_folder_loads_and_acts_as_its_source(member_folder, run, tmp_path):
    out, member = member_folder["out"], run / "seed_1"
    tensors = load_file(out / "model.safetensors")
    saved = load_checkpoint(member / "validated_policy.pt")
    for key, value in saved["policy"].items():
        assert torch.equal(tensors[f"policy.{key}"], value)
    for key, value in saved["observation_stats"].items():
        assert torch.equal(tensors[f"observation_stats.{key}"], value)
    assert len(tensors) == len(saved["policy"]) + len(saved["observation_stats"])

    source = rlpipe.load_agent(run=member, checkpoint="validated")
    shared = rlpipe.load_agent(run=out)
    assert shared.checkpoint == out / "model.safetensors" and shared.config == source.config
    env = source.make_env(seed=3)
    obs, _ = env.reset()
    source.reset()
    shared.reset()
    for _ in range(40):
        action = source.act(obs)
        assert shared.act(obs) == action
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            obs, _ = env.reset()
            source.reset()
            shared.reset()
    # src/evaluate.py's evaluation of the folder repeats the card's episodes.
    again = rlpipe.evaluate(run=out, episodes=3, out=tmp_path)
    assert again["returns"] == json.loads((out / "eval.json").read_text())["returns"]


def test_a_shipped_agent_packages_and_its_folder_acts_as_it_does(tmp_path):
    done = package(compose("package", ["pretrained=dqn_mountaincar", "episodes=2", "video=none", f"out={tmp_path}"]))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["README.md", "config.yaml", "eval.json", "model.onnx",
                                                          "model.safetensors", "onnx_check.json"]
    assert done["command"].startswith("python src/train.py algo=dqn env=mountaincar")
    text = (tmp_path / "README.md").read_text()
    assert "replay.gif" not in text and "![" not in text and 'rlpipe.load_agent(pretrained="dqn_mountaincar")' in text
    source, shared = rlpipe.load_agent(pretrained="dqn_mountaincar"), rlpipe.load_agent(run=tmp_path)
    env = source.make_env(seed=2)
    obs, _ = env.reset()
    for _ in range(50):
        action = source.act(obs)
        assert shared.act(obs) == action
        obs, *_ = env.step(action)


@pytest.mark.parametrize("name", pretrained_names())
def test_each_shipped_agent_has_a_card_of_its_evaluation(name):
    path = PRETRAINED_DIR / name / "README.md"
    config = yaml.safe_load((PRETRAINED_DIR / name / "config.yaml").read_text())
    shipped_eval = json.loads((PRETRAINED_DIR / name / "eval.json").read_text())
    card = ModelCard.load(path)
    assert card.data.library_name == "rlpipe" and config["env"]["name"] in card.data.tags
    model, result = _eval_result(path)
    assert model == config["algo"]["name"].upper() and result.dataset_type == config["env"]["name"]
    # The shipped eval.json's 100 episodes, re-measured by the script: this build's float32 maths ends a few of
    # ppo_lunarlander_continuous's episodes a few steps apart from the build that shipped it (261.32 +/- 21.14
    # against 261.33 +/- 21.15); the other five gave the same two decimals.
    # 100 episodes, seeds 2-101, or for sac_halfcheetah 1000-1099 and ppo_pong's 30 games 1000-1029 (seeds they
    # never trained on)
    seeds = shipped_eval["episode_seeds"]
    assert len(seeds) == (30 if config["env"].get("atari") is not None else 100)
    assert f"over {len(seeds)} deterministic episodes, seeds {seeds[0]}-{seeds[-1]}" in card.text
    mean, std = (float(x) for x in result.metric_value.split(" +/- "))
    assert mean == pytest.approx(shipped_eval["mean"], abs=0.02) and std == pytest.approx(shipped_eval["std"], abs=0.02)
    assert f"pretrained={name}" in card.text and "/work/" not in card.text and "/tmp/" not in card.text
    # Its model.safetensors holds policy.pt's weights.
    tensors = load_file(PRETRAINED_DIR / name / "model.safetensors")
    policy = load_checkpoint(PRETRAINED_DIR / name / "policy.pt")["policy"]
    assert tensors.keys() == {f"policy.{key}" for key in policy}
    assert all(torch.equal(tensors[f"policy.{key}"], value) for key, value in policy.items())


@pytest.mark.parametrize("case", ["truncated", "foreign"])
def test_a_damaged_or_foreign_model_file_is_refused_with_a_reason(case, tmp_path):
    from safetensors.torch import save_file

    shipped = PRETRAINED_DIR / "dqn_mountaincar"
    (tmp_path / "config.yaml").write_text((shipped / "config.yaml").read_text())
    model = tmp_path / "model.safetensors"
    if case == "truncated":
        model.write_bytes((shipped / "model.safetensors").read_bytes()[:-100])
    else:
        save_file({"weight": torch.zeros(3)}, model, metadata={"format": "pt"})
    reason = {"truncated": "is truncated or corrupted (Error while deserializing header",
              "foreign": "is a safetensors file but not an rlpipe model (no rlpipe metadata)"}[case]
    with pytest.raises(AgentLoadError, match=re.escape(f"{model} {reason}")):
        rlpipe.load_agent(run=tmp_path)


def test_a_shipped_card_is_what_the_script_writes(tmp_path):
    """dqn_mountaincar's (100 episodes in seconds): its card and weights as docs/guide/sharing.md regenerates them."""
    package(compose("package", ["pretrained=dqn_mountaincar", "video=none", f"out={tmp_path}"]))
    shipped = PRETRAINED_DIR / "dqn_mountaincar"
    assert (tmp_path / "README.md").read_text() == (shipped / "README.md").read_text()
    written, kept = (load_file(d / "model.safetensors") for d in (tmp_path, shipped))
    assert written.keys() == kept.keys() and all(torch.equal(written[k], kept[k]) for k in kept)
    with safe_open(tmp_path / "model.safetensors", "pt") as a, safe_open(shipped / "model.safetensors", "pt") as b:
        assert a.metadata() == b.metadata() == {"library": "rlpipe", "format": "pt", "algo": "dqn",
                                                "env": "MountainCar-v0", "iteration": "144000"}


def _package_cli(args: list[str], cwd: Path, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(ROOT / "src" / "package.py"), *args], cwd=cwd, capture_output=True,
                          text=True, env=dict(os.environ, PYTHONWARNINGS="ignore", **env), timeout=300)


@pytest.mark.parametrize("case", ["missing", "unknown_pretrained"])
def test_bad_input_is_one_line_and_exit_code_2(case, tmp_path):
    shipped = ", ".join(pretrained_names())
    args, line = {
        "missing": ([f"run={tmp_path}/missing"], f"{tmp_path}/missing is not a run directory: it has no config.yaml"),
        "unknown_pretrained": (["pretrained=nope"], f"no pretrained agent 'nope'; shipped: {shipped}"),
    }[case]
    proc = _package_cli(args, tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [f"package: {line}"]
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_a_run_of_members_and_an_out_that_holds_a_run_are_refused(run):
    with pytest.raises(AgentLoadError, match=re.escape(f"{run} trained 2 members together: package one of them, "
                                                       f"run={run}/seed_0 (seeds 0..1)")):
        package(compose("package", [f"run={run}"]))
    for out in (run, run / "seed_0"):  # its config.yaml is never overwritten
        with pytest.raises(ConfigError, match=re.escape(f"out={out} holds a run or a shipped agent")):
            package(compose("package", [f"run={run / 'seed_0'}", f"out={out}"]))
    with pytest.raises(ConfigError, match="video='avi': use gif, mp4 or none"):
        package(compose("package", [f"run={run / 'seed_0'}", "video=avi"]))
    assert not (run / "seed_0" / "hub").exists()


def test_a_failed_upload_is_one_line_after_the_folder_is_written(tmp_path):
    # Offline mode: huggingface_hub refuses before any request, so nothing reaches the network.
    proc = _package_cli(["pretrained=sac_pendulum", "episodes=1", "video=none", f"out={tmp_path}/hub",
                         "push=someone/rlpipe-sac-pendulum"], tmp_path, HF_HUB_OFFLINE="1")
    assert proc.returncode == 1
    [line] = proc.stderr.strip().splitlines()
    assert line.startswith("package: push=someone/rlpipe-sac-pendulum: the upload failed (OfflineModeIsEnabled: ")
    assert (tmp_path / "hub" / "README.md").is_file() and (tmp_path / "hub" / "model.safetensors").is_file()

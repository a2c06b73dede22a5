"""Observation normalisation by frozen per-member statistics (env.observation_stats_steps)."""

from __future__ import annotations

import json
import subprocess
import sys

import torch

from conftest import ROOT, SMALL, compose_config
from rlpipe.observation_stats import MemberObservationNorm, measure
from rlpipe.run_directory import load_checkpoint
from test_members import _rows

PPO_STATS = [o for o in SMALL if not o.startswith("algo.")] + [
    "algo=ppo", "env=cartpole", "trainer.iterations=12", "trainer.eval_every=4", "trainer.log_every=2",
    "env.num_envs=2", "algo.num_steps=16", "algo.batch_size=8", "algo.num_epochs=2", "env.observation_stats_steps=30"]


def test_each_member_is_normalised_by_its_own_statistics():
    loc, scale = torch.tensor([[0.0, 1.0], [10.0, -1.0]]), torch.tensor([[1.0, 2.0], [5.0, 0.5]])
    obs = torch.arange(12.0).reshape(6, 2)  # 2 members x 3 copies, member-major
    out = MemberObservationNorm(loc, scale, "observation")._apply_transform(obs)
    torch.testing.assert_close(out[:3], (obs[:3] - loc[0]) / scale[0])
    torch.testing.assert_close(out[3:], (obs[3:] - loc[1]) / scale[1])


def test_a_members_statistics_depend_on_its_own_seed_alone():
    env = compose_config(PPO_STATS).env
    pair, other, solo = measure(env, [0, 1], 30), measure(env, [0, 5], 30), measure(env, [0], 30)
    for key in ("loc", "scale"):
        torch.testing.assert_close(pair[key][0], solo[key][0])
        torch.testing.assert_close(pair[key][0], other[key][0])
        assert not torch.equal(pair[key][1], other[key][1])
    assert (pair["scale"] > 0).all() and pair["loc"].shape == (2, 4)


def test_statistics_are_frozen_saved_with_the_policy_and_used_wherever_it_acts(tmp_path):
    """Training, the trainer's final evaluation, a loaded agent (evaluate.py) and init_from all read
    the observations through the same member's statistics; changing one member's seed leaves the
    other's training unchanged."""
    from rlpipe.trainer import setup, train

    cfg = compose_config(PPO_STATS)
    train(cfg, tmp_path / "a", member_seeds=[0, 1])
    train(cfg, tmp_path / "b", member_seeds=[0, 5])
    assert _rows(tmp_path / "a" / "seed_0" / "metrics.csv") == _rows(tmp_path / "b" / "seed_0" / "metrics.csv")
    measured = measure(cfg.env, [0, 1], 30)
    for k, seed in enumerate((0, 1)):
        member = tmp_path / "a" / f"seed_{seed}"
        saved = load_checkpoint(member / "validated_policy.pt")["observation_stats"]
        for key in ("loc", "scale"):
            torch.testing.assert_close(saved[key], measured[key][k])
        summary = json.loads((member / "summary.json").read_text())
        ev = subprocess.run([sys.executable, str(ROOT / "src" / "evaluate.py"), f"run={member}", "checkpoint=validated",
                             f"episodes={cfg.trainer.final_eval_episodes}", f"out={tmp_path}/ev"],
                            cwd=tmp_path, capture_output=True, text=True, timeout=300)
        assert ev.returncode == 0, ev.stderr[-2000:]
        report = json.loads(next((tmp_path / "ev").glob("eval_trained_*.json")).read_text())
        assert abs(report["mean"] - summary["final_return_mean"]) < 1e-3, (report["mean"], summary)
        (next((tmp_path / "ev").glob("eval_trained_*.json"))).unlink()
    # A run started from a member keeps that member's statistics, even with the option off.
    fresh = compose_config([*PPO_STATS, "env.observation_stats_steps=0", "num_seeds=2",
                            f"init_from={tmp_path / 'a' / 'seed_1'}"])
    run = setup(fresh, tmp_path / "c", resume=False, member_seeds=None)
    for key in ("loc", "scale"):
        torch.testing.assert_close(run.agent.observation_stats[key], measured[key][1].expand(2, -1))

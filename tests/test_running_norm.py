"""Running observation and reward normalisation per member (env.running_norm, rlpipe/running_norm.py)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import torch

from conftest import ROOT, SMALL, compose_config
from rlpipe.errors import ConfigError
from rlpipe.run_directory import load_checkpoint
from rlpipe.running_norm import RunningNorm
from test_members import _rows

PPO_NORM = [o for o in SMALL if not o.startswith("algo.")] + [
    "algo=ppo", "env=hopper", "env.max_episode_steps=60", "env.num_envs=2", "trainer.iterations=12",
    "trainer.eval_every=4", "trainer.log_every=2", "trainer.checkpoint_every=4", "algo.num_steps=16",
    "algo.batch_size=8", "algo.num_epochs=2", "algo.actor.num_cells=[16]", "algo.critic.num_cells=[16]",
    "env.running_norm.observation=true", "env.running_norm.reward=true"]


def _moments_with_prior(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and variance of SB3's RunningMeanStd after seeing the rows of x in any batches: its
    prior (count 1e-4, mean 0, var 1) pooled with the data, computed in one go."""
    c0, n = 1e-4, len(x)
    mean = x.sum(0) / (c0 + n)
    m2 = c0 * (1.0 + mean ** 2) + ((x - mean) ** 2).sum(0)
    return mean, m2 / (c0 + n)


def test_observation_statistics_are_the_pooled_moments_of_every_batch():
    rng = np.random.default_rng(0)
    batches = [rng.normal(3.0, 2.0, size=(n, 5)) for n in (1, 7, 40, 3)]
    norm = RunningNorm(1, 5, 1, observation=True, reward=False, gamma=0.99)
    for b in batches:
        norm.update_observations(torch.from_numpy(b)[None])
    mean, var = _moments_with_prior(np.concatenate(batches))
    np.testing.assert_allclose(norm.obs_mean[0].numpy(), mean, rtol=1e-12)
    np.testing.assert_allclose(norm.obs_var[0].numpy(), var, rtol=1e-12)
    out = norm.normalise_observations(torch.from_numpy(batches[0])[None], slice(0, 1))
    np.testing.assert_allclose(out[0].numpy(), np.clip((batches[0] - mean) / np.sqrt(var + 1e-8), -10, 10))


def test_rewards_are_scaled_by_the_std_of_each_copys_discounted_return_which_restarts_at_an_episode_end():
    gamma, rewards = 0.9, [1.0, 2.0, -1.0, 0.5, 3.0]
    done = [False, True, False, False, False]  # the second step ends copy 0's episode
    norm = RunningNorm(1, 1, 1, observation=False, reward=True, gamma=gamma)
    returns, ret, seen = [], 0.0, []
    for r, d in zip(rewards, done, strict=True):
        ret = ret * gamma + r
        seen.append(ret)
        _, var = _moments_with_prior(np.array(seen)[:, None])
        returns.append(np.clip(r / np.sqrt(var[0] + 1e-8), -10, 10))
        out = norm.scale_rewards(torch.tensor([[r]], dtype=torch.float64), torch.tensor([[d]]))
        np.testing.assert_allclose(out.item(), returns[-1], rtol=1e-12)
        ret = 0.0 if d else ret
    assert norm.returns.item() == pytest.approx(ret)


def test_a_members_statistics_are_its_own_copies_alone():
    rng = np.random.default_rng(1)
    mine, other = rng.normal(size=(6, 3, 4)), rng.normal(5.0, 3.0, size=(6, 3, 4))
    solo = RunningNorm(1, 4, 3, observation=True, reward=True, gamma=0.99)
    pair = RunningNorm(2, 4, 3, observation=True, reward=True, gamma=0.99)
    for t in range(6):
        solo.update_observations(torch.from_numpy(mine[t])[None])
        pair.update_observations(torch.from_numpy(np.stack([mine[t], other[t]])))
        r = torch.from_numpy(np.stack([mine[t, :, 0], other[t, :, 0]]))
        done = torch.zeros(2, 3, dtype=torch.bool)
        # float64 round-off apart (a reduction's order may differ with the batch's shape)
        torch.testing.assert_close(pair.scale_rewards(r, done)[0], solo.scale_rewards(r[:1], done[:1])[0],
                                   rtol=1e-13, atol=0)
    torch.testing.assert_close(pair.obs_mean[0], solo.obs_mean[0], rtol=1e-13, atol=0)
    torch.testing.assert_close(pair.obs_var[0], solo.obs_var[0], rtol=1e-13, atol=0)


@pytest.mark.parametrize(("extra", "says"), [
    (["algo=sac", "env=pendulum"], "algo='sac' is out of range: it must be an on-policy algorithm (a2c, ppo)"),
    (["collector.num_workers=2"], "collector.num_workers=2 is out of range: it must be 1"),
    (["env.observation_stats_steps=10"], "env.observation_stats_steps=10 is out of range: it must be 0"),
])
def test_what_running_statistics_cannot_serve_is_refused_with_one_line(tmp_path, extra, says):
    from rlpipe.trainer import train

    overrides = [o for o in PPO_NORM if not o.startswith(("algo.", "algo="))] if "algo=sac" in extra else PPO_NORM
    with pytest.raises(ConfigError) as err:
        train(compose_config([*overrides, *extra]), tmp_path / "run")
    assert str(err.value).startswith(says) and "\n" not in str(err.value), str(err.value)


def test_statistics_update_in_training_only_are_saved_with_each_candidate_and_used_wherever_it_acts(tmp_path):
    """The training env moves the statistics; evaluations do not. Each saved policy carries the
    statistics it was evaluated with, so evaluate.py reproduces the summary's return; a training
    checkpoint evaluates through its own; and changing one member's seed leaves the other's
    training unchanged."""
    from rlpipe.trainer import train

    cfg = compose_config(PPO_NORM)
    train(cfg, tmp_path / "a", member_seeds=[0, 1])
    train(cfg, tmp_path / "b", member_seeds=[0, 5])
    assert _rows(tmp_path / "a" / "seed_0" / "metrics.csv") == _rows(tmp_path / "b" / "seed_0" / "metrics.csv")
    last = load_checkpoint(tmp_path / "a" / "checkpoints" / "iter_00000012.pt")["agent"]["running_norm"]
    frames = 12 * 16 * 2  # iterations x steps x copies, per member
    for key in ("obs_count", "ret_count"):  # one observation and one return per copy and step (SB3's counts)
        assert last[key].tolist() == pytest.approx([frames + 1e-4] * 2), key
    for seed in (0, 1):
        member = tmp_path / "a" / f"seed_{seed}"
        summary = json.loads((member / "summary.json").read_text())
        saved = load_checkpoint(member / "validated_policy.pt")["observation_stats"]
        assert saved["clip"].tolist() == [10.0] and (saved["scale"] > 0).all()
        for checkpoint, expected in (("validated", summary["final_return_mean"]), ("latest", None)):
            out = tmp_path / f"ev_{seed}_{checkpoint}"
            ev = subprocess.run([sys.executable, str(ROOT / "src" / "evaluate.py"), f"run={member}",
                                 f"checkpoint={checkpoint}", f"episodes={cfg.trainer.final_eval_episodes}",
                                 f"out={out}", *([] if expected is not None else [f"seed={seed + 2}"])],
                                cwd=tmp_path, capture_output=True, text=True, timeout=300)
            assert ev.returncode == 0, ev.stderr[-2000:]
            report = json.loads(next(out.glob("eval_trained_*.json")).read_text())
            # latest: the last weights through the last statistics, on the test episodes
            target = expected if expected is not None else summary["last_policy_return"]["mean"]
            assert abs(report["mean"] - target) < 1e-3, (checkpoint, report["mean"], target)


def test_a_transferred_policy_with_statistics_cannot_start_running_ones(tmp_path):
    from rlpipe.trainer import train

    train(compose_config(PPO_NORM), tmp_path / "a")
    with pytest.raises(ConfigError, match="init_from"):
        train(compose_config([*PPO_NORM, f"init_from={tmp_path / 'a'}"]), tmp_path / "b")

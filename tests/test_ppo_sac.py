"""PPO and SAC in the generic trainer: PPO's epochs of member-own shuffled minibatches, SAC's losses
and temperature, their one-line refusals, and whole runs (several seeds, evaluation, a video)."""

from __future__ import annotations

import json
import sys

import pytest
import torch

from conftest import ROOT, SMALL, compose_config
from rlpipe.algos import make_agent
from rlpipe.envs import make_env
from rlpipe.errors import ConfigError
from rlpipe.schedules import LinearAnneal
from rlpipe.trainer import train

sys.path.insert(0, str(ROOT / "src"))
from evaluate import evaluate  # noqa: E402
from test_evaluate import eval_config  # noqa: E402

RUN = [o for o in SMALL if not o.startswith("algo.")]
PPO_SMALL = [*RUN, "algo=ppo", "env=cartpole", "trainer.iterations=12", "trainer.eval_every=4", "trainer.log_every=2",
             "trainer.checkpoint_every=4", "env.num_envs=2", "algo.num_steps=16", "algo.batch_size=8",
             "algo.num_epochs=2"]
SAC_SMALL = [*RUN, "algo=sac", "env=pendulum", "trainer.iterations=60", "trainer.eval_every=20",
             "trainer.log_every=10", "trainer.checkpoint_every=20", "algo.init_random_frames=40",
             "algo.batch_size=16", "algo.buffer_size=1000", "algo.actor.num_cells=[16]", "algo.critic.num_cells=[16]"]


def _agent(overrides, seeds=None):
    cfg = compose_config(overrides)
    env = make_env(cfg.env, train=True, seed=0)
    return make_agent(cfg.algo, env, iterations=10, seeds=seeds), cfg


def test_ppo_epochs_shuffle_each_members_own_frames_into_every_minibatch():
    members, copies, steps = 2, 2, 8
    agent, cfg = _agent(["algo=ppo", "env=cartpole", f"env.num_envs={copies}", f"algo.num_steps={steps}",
                         "algo.batch_size=4", "algo.num_epochs=3"], seeds=[0, 1])
    env = make_env(cfg.env, train=True, seed=[0, 1])
    batch = env.rollout(steps, agent.collect_policy, break_when_any_done=False)  # [K * copies, T], member-major
    with torch.no_grad():
        batch = agent.advantage(batch)
    # Each frame's index in its first observation entry (minibatches carry only what the loss reads).
    batch["observation"][..., 0] = torch.arange(batch.numel(), dtype=torch.float32).reshape(batch.shape)
    per_member = copies * steps
    minibatches = list(agent.minibatches(batch))
    assert set(minibatches[0].keys(True, True)) == {"observation", "action", "action_log_prob", "advantage",
                                                    "value_target", "state_value"}
    for mb in minibatches:
        mb["frame"] = mb["observation"][:, 0].long()
    assert len(minibatches) == 3 * per_member // 4 == agent.updates_per_batch
    epochs = [minibatches[i:i + 4] for i in range(0, 12, 4)]
    for epoch in epochs:
        for k in range(members):  # every frame of member k once per epoch, only in member k's rows
            frames = torch.cat([mb["frame"][4 * k:4 * (k + 1)] for mb in epoch])
            assert sorted(frames.tolist()) == list(range(k * per_member, (k + 1) * per_member))
        for mb in epoch:  # advantages normalised per member within each minibatch
            adv = mb["advantage"].reshape(members, -1)
            torch.testing.assert_close(adv.mean(1), torch.zeros(members), atol=1e-5, rtol=0)
            torch.testing.assert_close(adv.std(1), torch.ones(members), atol=1e-3, rtol=0)
    assert [mb["frame"].tolist() for mb in epochs[0]] != [mb["frame"].tolist() for mb in epochs[1]]  # reshuffled


@pytest.mark.parametrize("seeds", [None, [0, 1]], ids=["one_seed", "two_members"])
def test_ppo_ratio_is_one_on_the_first_minibatch_and_moves_after_an_update(seeds):
    """Before any update the policy is the one that collected the batch: the probability ratio of
    every row of the first minibatch is 1 (ClipPPOLoss's own mean and max ratio). After one step it
    is not, on the next minibatch."""
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    from rlpipe.update import make_update

    agent, cfg = _agent(["algo=ppo", "env=cartpole", "env.num_envs=2", "algo.num_steps=16", "algo.batch_size=8",
                         "algo.num_epochs=2", "algo.actor.lr=0.01"], seeds=seeds)
    env = make_env(cfg.env, train=True, seed=seeds or 0)
    with set_exploration_type(ExplorationType.RANDOM), torch.no_grad():  # as the collector acts
        batch = agent.advantage(env.rollout(16, agent.collect_policy, break_when_any_done=False))
    minibatches = agent.minibatches(batch)
    first = next(minibatches)
    with torch.no_grad():
        out = agent.loss(first)
    assert out["mean_ratio"].item() == pytest.approx(1.0, abs=1e-6)
    assert out["max_ratio"].item() == pytest.approx(1.0, abs=1e-6)  # max 1 and mean 1: every row's ratio is 1
    assert out["clip_fraction"].item() == 0
    make_update(agent, compile=False)(first)
    with torch.no_grad():
        out = agent.loss(next(minibatches))
    assert abs(out["max_ratio"].item() - 1.0) > 1e-4


@pytest.mark.parametrize("seeds", [None, [0, 1]], ids=["one_seed", "two_members"])
@pytest.mark.parametrize("target,direction", [(5.0, 1), (-5.0, -1)], ids=["target_above", "target_below"])
def test_sac_temperature_moves_toward_the_target_entropy(seeds, target, direction):
    """A tanh-Normal on Pendulum's [-2, 2] has entropy at most log 4: a target of +5 lies above the
    policy's entropy, so the temperature must rise (more entropy wanted); a target of -5 lies below
    it, so the temperature must fall. Every member's own temperature moves that way."""
    from tensordict import TensorDict

    from rlpipe.update import make_update

    agent, _ = _agent(["algo=sac", "env=pendulum", "algo.actor.num_cells=[16]", "algo.critic.num_cells=[16]",
                       f"algo.target_entropy={target}"], seeds=seeds)
    members, rows = len(seeds or [0]), 64
    g = torch.Generator().manual_seed(0)
    n = members * rows
    done = torch.zeros(n, 1, dtype=torch.bool)
    batch = TensorDict({
        "observation": torch.randn(n, 3, generator=g), "action": torch.rand(n, 1, generator=g) * 4 - 2,
        "next": {"observation": torch.randn(n, 3, generator=g), "reward": torch.randn(n, 1, generator=g),
                 "terminated": done, "done": done.clone(), "truncated": done.clone()},
    }, [n])
    if members > 1:
        batch = batch.reshape(members, rows)  # SAC's members take [K, M] batches (one temperature each)
    before = agent.loss.log_alpha.detach().clone().reshape(-1)
    update = make_update(agent, compile=False)
    for _ in range(3):
        update(batch)
    moved = agent.loss.log_alpha.detach().reshape(-1) - before
    assert moved.shape == (members,) and (torch.sign(moved) == direction).all(), moved


def test_clip_range_anneals_linearly_and_resumes_where_it_was():
    value = torch.tensor(0.2)
    anneal = LinearAnneal(value, 0.2, 0.0, steps=4)
    for _ in range(3):
        anneal.step()
    assert value.item() == pytest.approx(0.05)
    fresh_value = torch.tensor(0.2)
    fresh = LinearAnneal(fresh_value, 0.2, 0.0, steps=4)
    fresh.load_state_dict(anneal.state_dict())
    assert fresh_value.item() == pytest.approx(0.05)
    fresh.step()
    fresh.step()
    assert fresh_value.item() == 0.0


@pytest.mark.parametrize("overrides,message", [
    (["algo=sac", "env=cartpole"], "algo=sac needs a continuous action space"),
])
def test_what_ppo_and_sac_cannot_do_is_one_line(overrides, message):
    with pytest.raises(ConfigError, match=message):
        _agent(overrides)


@pytest.mark.parametrize("overrides,message", [
    (["algo.actor.network=lstm"], r"algo.actor.network='lstm' is out of range: it must be mlp for algo=ppo"),
    (["algo.num_steps=10", "algo.batch_size=64"],
     r"algo.batch_size=64 is out of range: it must be a divisor of the frames each batch holds per member "
     r"\(algo.num_steps x env.num_envs = 80\)"),
])
def test_ppos_own_rules_refuse_a_config_before_anything_is_built(overrides, message):
    from rlpipe.config import check_config

    with pytest.raises(ConfigError, match=message):
        check_config(compose_config(["algo=ppo", "env=cartpole", *overrides]))


@pytest.mark.parametrize("overrides", [PPO_SMALL, SAC_SMALL, [*[o for o in SAC_SMALL if o != "algo=sac"], "algo=td3"]],
                         ids=["ppo", "sac", "td3"])
def test_a_several_seed_run_trains_evaluates_and_films_each_member(tmp_path, overrides):
    summary = train(compose_config([*overrides, "num_seeds=2", "trainer.video_every=12"]), tmp_path / "run")
    assert summary["seeds"] == [0, 1] and set(summary["members"]) == {"0", "1"}
    for seed in (0, 1):
        member = tmp_path / "run" / f"seed_{seed}"
        assert json.loads((member / "summary.json").read_text())["seed"] == seed
        report = evaluate(eval_config([f"run={member}", "checkpoint=best", "episodes=2"]))
        assert len(report["returns"]) == 2
    assert any((tmp_path / "run" / "seed_0" / "videos").iterdir())


def test_sac_logs_its_temperature_and_learns_it(tmp_path):
    train(compose_config(SAC_SMALL), tmp_path / "run")
    header = (tmp_path / "run" / "metrics.csv").read_text().splitlines()[0].split(",")
    assert "alpha" in header and "epsilon" not in header
    rows = [dict(zip(header, line.split(","), strict=True)) for line in
            (tmp_path / "run" / "metrics.csv").read_text().splitlines()[1:]]
    alphas = [float(r["alpha"]) for r in rows if r["alpha"]]
    assert alphas[0] != alphas[-1] and all(a > 0 for a in alphas)


def test_orthogonal_init_and_a_state_independent_scale():
    agent, cfg = _agent(["algo=ppo", "env=pendulum", "algo.init=orthogonal", "algo.actor.scale=parameter"],
                        seeds=[0, 1])
    from rlpipe.policies import GaussianHeads

    heads = next(m for m in agent.policy.modules() if isinstance(m, GaussianHeads))
    assert heads.log_scale.shape == (2, 1) and torch.equal(heads.log_scale, torch.zeros(2, 1))  # scale 1
    w = heads.loc.weight[0]  # member 0's policy head: orthogonal rows of norm 0.01
    torch.testing.assert_close(w @ w.T, torch.eye(1) * 1e-4)
    with torch.no_grad():
        heads.log_scale.copy_(torch.tensor([[0.0], [1.0]]))  # members apart: member k's rows take its own
    _, scale = heads(torch.randn(2 * 3, heads.loc.weight.shape[-1]))
    torch.testing.assert_close(scale, torch.tensor([[1.0]] * 3 + [[torch.e]] * 3))


def test_a_one_seed_run_with_a_state_independent_scale_saves_a_loadable_best_policy(tmp_path):
    """With one seed nothing is stacked: the best policy keeps the whole log-scale."""
    overrides = [o for o in PPO_SMALL if o != "env=cartpole"] + ["env=pendulum", "algo.actor.scale=parameter"]
    train(compose_config(overrides), tmp_path / "run")
    report = evaluate(eval_config([f"run={tmp_path / 'run'}", "checkpoint=best", "episodes=2"]))
    assert len(report["returns"]) == 2


def test_sac_ou_noise_is_added_in_collection_carried_reset_at_episode_starts_and_not_evaluated():
    from torchrl.envs import ExplorationType, set_exploration_type

    agent, cfg = _agent([*SAC_SMALL, "algo.ou_noise.enabled=true", "algo.ou_noise.sigma=0.8"])
    x = cfg.algo.ou_noise
    env = make_env(cfg.env, train=True, seed=0, policy_transforms=agent.env_transforms)
    td = env.reset()
    assert td["is_init"].all()
    low, high = env.action_spec.space.low, env.action_spec.space.high
    with set_exploration_type(ExplorationType.RANDOM):
        torch.manual_seed(1)
        sampled = agent.policy(td.clone())["action"]
        torch.manual_seed(1)
        first = agent.collect_policy(td.clone())
        noise = first["_ou_prev_noise"]
        assert (first["_ou_steps"] == 1).all() and noise.abs().min() > 0
        assert torch.allclose(first["action"], (sampled + noise).clamp(low, high))
        # The next step continues the same noise: noise' = noise + theta (0 - noise) dt + sigma sqrt(dt) N(0, 1).
        nxt = first.clone().set("is_init", torch.zeros_like(td["is_init"]))
        nxt.get("is_init")[0] = True  # copy 0 starts a new episode: its noise starts again from 0
        torch.manual_seed(2)
        agent.policy(nxt.clone())
        draw = torch.randn_like(noise)
        torch.manual_seed(2)
        second = agent.collect_policy(nxt)
    step = x.sigma * x.dt ** 0.5 * draw
    assert second["_ou_steps"].tolist() == [1] + [2] * (len(noise) - 1)
    assert torch.allclose(second["_ou_prev_noise"][1:], noise[1:] * (1 - x.theta * x.dt) + step[1:])
    assert torch.allclose(second["_ou_prev_noise"][0], step[0])
    with set_exploration_type(ExplorationType.DETERMINISTIC):  # evaluation acts without it
        assert torch.equal(agent.collect_policy(td.clone())["action"], agent.policy(td.clone())["action"])

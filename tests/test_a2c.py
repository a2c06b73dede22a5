"""A2C: returns and advantages, the Gaussian actor, worker-count invariance, and learning CartPole."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from conftest import compose_config
from rlpipe.algos.a2c import make_agent
from rlpipe.envs import make_env
from rlpipe.update import make_update


def _agent(env_name="cartpole", overrides=()):
    cfg = compose_config(["algo=a2c", f"env={env_name}", "env.num_envs=1", *overrides])
    env = make_env(cfg.env, train=True, seed=0)
    return make_agent(cfg.algo, env, iterations=10), env, cfg


def test_returns_and_advantages_match_a_hand_computation():
    agent, _, _ = _agent(overrides=["algo.gamma=0.5"])
    critic = agent.loss.critic_network
    # A critic that values every state at 2.0: V(s) = 2.
    for p in critic.parameters():
        torch.nn.init.zeros_(p)
    torch.nn.init.constant_(critic.module[-1].bias, 2.0)
    reward = torch.tensor([1.0, 1.0, 1.0, 1.0, 1.0])
    terminated = torch.tensor([False, True, False, False, False])  # step 1 ends an episode
    td = TensorDict({
        "observation": torch.zeros(5, 4), "action": torch.zeros(5, dtype=torch.long),
        "next": {"observation": torch.zeros(5, 4), "reward": reward[:, None], "terminated": terminated[:, None],
                 "done": terminated[:, None], "truncated": torch.zeros(5, 1, dtype=torch.bool)},
    }, [5])
    with torch.no_grad():
        agent.loss.value_estimator(td)
    # Discounted returns within the segment, bootstrapped with V=2 after the last step, cut at the terminal.
    g4 = 1 + 0.5 * 2.0
    g3 = 1 + 0.5 * g4
    g2 = 1 + 0.5 * g3
    g1 = 1.0  # terminal: no bootstrap
    g0 = 1 + 0.5 * g1
    returns = torch.tensor([g0, g1, g2, g3, g4])
    torch.testing.assert_close(td["value_target"].squeeze(-1), returns)
    torch.testing.assert_close(td["advantage"].squeeze(-1), returns - 2.0)


def test_report_bootstrap_uses_the_last_state_acted_in():
    """experiment=lunarlander_a2c_report replays the report code's V(s_{T-1}) bootstrap."""
    from rlpipe.algos.a2c import bootstrap_from_last_state

    agent, _, _ = _agent(overrides=["algo.gamma=0.5"])
    critic = agent.loss.critic_network
    for p in critic.parameters():
        torch.nn.init.zeros_(p)
    with torch.no_grad():
        critic.module[0].weight[0, 0] = 1.0  # V(s) = relu(s_0) through the first layer
        critic.module[2].weight.fill_(1.0 / critic.module[2].weight.shape[1])  # ...and the mean of the rest
        critic.module[4].weight.fill_(1.0)
    v = lambda obs: critic(TensorDict({"observation": obs}, obs.shape[:1]))["state_value"].squeeze(-1)  # noqa: E731
    obs = torch.tensor([[1.0, 0, 0, 0], [2.0, 0, 0, 0], [3.0, 0, 0, 0]])  # s_0, s_1 (last acted in), s_2
    td = TensorDict({
        "observation": obs[:2], "action": torch.zeros(2, dtype=torch.long),
        "next": {"observation": obs[1:], "reward": torch.ones(2, 1), "terminated": torch.zeros(2, 1, dtype=torch.bool),
                 "done": torch.zeros(2, 1, dtype=torch.bool), "truncated": torch.zeros(2, 1, dtype=torch.bool)},
    }, [2])
    with torch.no_grad():
        v_last, v_next = v(obs[1:2]).item(), v(obs[2:3]).item()
        assert v_last != v_next
        correct, report = td.clone(), bootstrap_from_last_state(td, "observation")
        agent.loss.value_estimator(correct)
        agent.loss.value_estimator(report)
    assert torch.equal(td["next", "observation"], obs[1:])  # the collector's data is left alone
    assert correct["value_target"][-1].item() == pytest.approx(1 + 0.5 * v_next)
    assert report["value_target"][-1].item() == pytest.approx(1 + 0.5 * v_last)


def test_gaussian_actor_shapes_bounds_and_log_prob():
    agent, env, _ = _agent("lunarlander_continuous")
    actor = agent.policy
    obs = torch.randn(64, 8) * 3
    td = actor(TensorDict({"observation": obs}, [64]))
    assert td["action"].shape == (64, 2) and td["loc"].shape == (64, 2) and td["scale"].shape == (64, 2)
    assert (td["loc"].abs() <= 1).all() and (td["scale"] > 0).all()
    per_dim = torch.distributions.Normal(td["loc"], td["scale"]).log_prob(td["action"])
    torch.testing.assert_close(td["action_log_prob"], per_dim.sum(-1))
    from torchrl.envs import ExplorationType, set_exploration_type

    with set_exploration_type(ExplorationType.DETERMINISTIC):
        greedy = actor(TensorDict({"observation": obs}, [64]))
    torch.testing.assert_close(greedy["action"], greedy["loc"])  # evaluation acts with the mean


def _fixed_segment(num_workers: int, steps: int, seed: int = 0) -> TensorDict:
    g = torch.Generator().manual_seed(seed)
    n = num_workers * steps
    obs = torch.randn(n + 1, 4, generator=g)
    terminated = torch.zeros(n, 1, dtype=torch.bool)
    terminated[10] = terminated[40] = True
    flat = TensorDict({
        "observation": obs[:-1], "action": torch.randint(0, 2, (n,), generator=g),
        "next": {"observation": obs[1:], "reward": torch.randn(n, 1, generator=g), "terminated": terminated,
                 "done": terminated.clone(), "truncated": torch.zeros(n, 1, dtype=torch.bool)},
    }, [n])
    return flat.reshape(num_workers, steps)  # worker w holds steps [w * steps, (w + 1) * steps)


def _grads(agent, batch):
    agent.loss.zero_grad()
    losses = agent.loss(batch)
    sum(v.mean() for k, v in losses.items() if k.startswith("loss")).backward()  # the losses are unreduced
    return torch.cat([p.grad.flatten() for p in agent.loss.parameters()])


def test_one_batch_over_workers_is_the_mean_of_the_workers_gradients():
    """The report averages each worker's gradient; one batch over all workers is the same update,
    so the worker count changes how many samples an update sees, not its maths."""
    torch.manual_seed(0)
    agent, _, _ = _agent(overrides=["algo.entropy_coef=0.01"])
    data = _fixed_segment(2, 32)
    torch.manual_seed(1)
    together = _grads(agent, data)
    per_worker = [_grads(agent, data[w : w + 1]) for w in range(2)]
    torch.testing.assert_close(together, (per_worker[0] + per_worker[1]) / 2, rtol=1e-5, atol=1e-7)


def test_one_worker_x_64_steps_is_the_same_update_as_two_workers_x_32():
    """Where worker 0's segment ends in a terminal state, the 64 steps of one worker and the 2 x 32 of
    two workers are the same transitions with the same returns: the update must be identical."""
    torch.manual_seed(0)
    agent, _, _ = _agent(overrides=["algo.entropy_coef=0.0"])
    data = _fixed_segment(2, 32)
    data["next", "terminated"][0, -1] = data["next", "done"][0, -1] = True  # the seam is an episode end
    two = _grads(agent, data)
    one = _grads(agent, data.reshape(1, 64))
    torch.testing.assert_close(one, two, rtol=1e-5, atol=1e-7)


def test_a2c_update_runs_through_the_trainers_update_step():
    agent, _, _ = _agent()
    update = make_update(agent, compile=False)
    before = [p.detach().clone() for p in agent.loss.parameters()]
    loss, terms = update(_fixed_segment(2, 32))
    assert torch.isfinite(loss)
    # each loss term apart (the metrics' columns), and the total is their sum
    assert set(terms) == {"loss_objective", "loss_critic", "loss_entropy"}
    torch.testing.assert_close(loss, sum(terms.values()))
    assert any(not torch.equal(b, p) for b, p in zip(before, agent.loss.parameters(), strict=True))


def test_actor_that_does_not_fit_the_action_space_is_refused():
    from rlpipe.errors import ConfigError

    with pytest.raises(ConfigError, match="does not fit this env's discrete actions"):
        _agent("cartpole", ["algo.actor.distribution=normal"])
    with pytest.raises(ConfigError, match="does not fit this env's continuous actions"):
        _agent("lunarlander_continuous", ["algo.actor.distribution=categorical"])


@pytest.mark.parametrize("seeds", [None, [0, 1]], ids=["one_seed", "two_members"])
@pytest.mark.parametrize("network,state_keys", [("gru", ["recurrent_state"]),
                                                ("lstm", ["recurrent_state_h", "recurrent_state_c"])])
def test_recurrent_actor_state_is_carried_and_reset_by_the_collector(network, state_keys, seeds):
    """Two members (`StackedRecurrent`): each member's state is reset at its own episode starts, and
    member 1's rows are what a one-seed actor with member 1's weights makes of them."""
    from torchrl.collectors import Collector
    from torchrl.modules import set_recurrent_mode

    from rlpipe.members import member_state_dict
    from rlpipe.stacked import StackedRecurrent

    torch.manual_seed(0)
    cfg = compose_config(["algo=a2c", "env=cartpole", "env.num_envs=2", f"algo.actor.network={network}"])
    copies = 2 * len(seeds or [0])
    agent = make_agent(cfg.algo, make_env(cfg.env, train=True, seed=0), iterations=10, seeds=seeds)
    assert any(isinstance(m, StackedRecurrent) for m in agent.policy.modules()) == (seeds is not None)
    env = make_env(cfg.env, train=True, seed=seeds or 0, policy_transforms=agent.env_transforms)
    collector = Collector(env, agent.collect_policy, frames_per_batch=copies * 100, total_frames=copies * 100)
    batch = next(iter(collector))
    collector.shutdown()
    assert batch.shape == (copies, 100)
    is_init = batch["is_init"].squeeze(-1)
    assert is_init[:, 0].all() and is_init[:, 1:].any(), "CartPole episodes under a fresh policy end within 100 steps"
    for key in state_keys:
        state = batch[key]
        assert (state[is_init] == 0).all()  # reset at every episode start
        carried = ~is_init[:, 1:]
        torch.testing.assert_close(state[:, 1:][carried], batch["next", key][:, :-1][carried])  # carried on
        assert state[:, 1:][carried].abs().sum() > 0
    # The loss re-runs each segment through the cell (recurrent mode): it must reproduce the
    # log-probabilities the collector sampled with, resets included.
    with torch.no_grad(), set_recurrent_mode(True):
        log_prob = agent.loss.actor_network.get_dist(batch.clone()).log_prob(batch["action"])
    torch.testing.assert_close(log_prob, batch["action_log_prob"], rtol=1e-4, atol=1e-5)
    assert type(agent.loss).__name__ == "SegmentA2CLoss"
    if seeds is not None:
        solo = make_agent(cfg.algo, make_env(cfg.env, train=True, seed=1), iterations=10)
        solo.policy.load_state_dict(member_state_dict(agent.policy, 1))
        with torch.no_grad(), set_recurrent_mode(True):
            own = solo.loss.actor_network.get_dist(batch[2:].clone()).log_prob(batch["action"][2:])
        torch.testing.assert_close(own, batch["action_log_prob"][2:], rtol=1e-4, atol=1e-5)


def test_first_layer_l2_is_keras_l2_on_the_first_weight_only():
    agent, _, _ = _agent(overrides=["algo.actor.l2=0.01", "algo.critic.l2=0.01"])
    decayed = [g for g in agent.optimizer.param_groups if g["weight_decay"] > 0]
    assert len(decayed) == 2 and all(g["weight_decay"] == 0.02 for g in decayed)  # d/dw 0.01 * ||w||^2
    first = agent.loss.actor_network.module[0].module[0].module[0]  # body -> trunk -> first Linear
    assert decayed[0]["params"][0] is first.weight and len(decayed[0]["params"]) == 1
    total = sum(len(g["params"]) for g in agent.optimizer.param_groups)
    assert total == len(list(agent.loss.actor_network.parameters())) + len(list(agent.loss.critic_network.parameters()))


def test_worker_processes_each_step_their_own_envs_and_train(tmp_path):
    """collector.num_workers=2: 2 worker processes x 2 env copies x num_steps frames per update, every
    worker seeded apart, and the run completes with its outputs."""
    from conftest import run_train

    run = tmp_path / "run"
    result = run_train(["algo=a2c", "env=cartpole", "collector.num_workers=2", "env.num_envs=2",
                        "algo.num_steps=8", "trainer.iterations=20", "trainer.eval_every=10", "trainer.log_every=10",
                        "trainer.checkpoint_every=10", "trainer.eval_episodes=2", "trainer.final_eval_episodes=2",
                        "trainer.compile=false", "trainer.progress_bar=false", f"hydra.run.dir={run}"], cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    import json

    summary = json.loads((run / "summary.json").read_text())
    assert summary["frames"] == 20 * 2 * 2 * 8


def test_worker_batches_stack_workers_with_distinct_seeds_and_current_weights():
    from functools import partial

    from hydra.utils import instantiate

    cfg = compose_config(["algo=a2c", "env=lunarlander_continuous", "env.num_envs=2", "collector.num_workers=2"])
    agent = make_agent(cfg.algo, make_env(cfg.env, train=True, seed=0), iterations=10)
    factories = [partial(make_env, cfg.env, train=True, seed=2 * w) for w in range(2)]  # as the trainer seeds them
    collector = instantiate(cfg.collector, _convert_="all", create_env_fn=factories, policy=agent.collect_policy,
                            frames_per_batch=2 * 2 * 16, total_frames=128)
    batches = iter(collector)
    batch = next(batches)
    assert batch.shape == (2, 2, 16)  # [worker, env copy, time]
    first = batch["observation"][:, :, 0].reshape(4, -1)
    assert len({tuple(o.tolist()) for o in first}) == 4  # four different starting states
    assert (batch["loc"].abs() < 0.99).all()
    # The workers act with the trainer's current weights: a change here shows in the next batch.
    with torch.no_grad():
        heads = next(m for m in agent.collect_policy.modules() if type(m).__name__ == "GaussianHeads")
        heads.loc.bias.fill_(10.0)
    batch = next(batches)
    collector.shutdown()
    assert (batch["loc"] > 0.99).all()


@pytest.mark.slow
def test_a2c_learns_cartpole(tmp_path):
    from rlpipe.trainer import train

    cfg = compose_config([
        "algo=a2c", "env=cartpole", "trainer.iterations=300", "trainer.eval_every=100", "trainer.eval_episodes=5",
        "trainer.final_eval_episodes=20", "trainer.compile=false", "trainer.progress_bar=false",
        "trainer.checkpoint_every=1000", "algo.actor.lr=1e-3", "algo.critic.lr=5e-3",
    ])
    summary = train(cfg, tmp_path / "run")
    assert summary["frames"] == 300 * 4 * 32
    assert summary["random_policy_return"] < 40
    assert summary["final_return_mean"] > 150, summary

"""Exploration schedule, Q-network initialisation and the replay buffer of the DQN recipe."""

from __future__ import annotations

import math

import pytest
import torch
from tensordict import TensorDict

from conftest import compose_config
from rlpipe.algos.dqn import make_agent
from rlpipe.envs import make_env
from rlpipe.networks import init_tf_agents_q_network, keras_variance_scaling_, mlp


def _agent(overrides=()):
    cfg = compose_config(["env.num_envs=1", *overrides])
    env = make_env(cfg.env, train=True, seed=0)
    return make_agent(cfg.algo, env, iterations=1000), env


@pytest.mark.parametrize("steps, expected", [(0, 1.0), (12_500, 0.505), (25_000, 0.01), (30_000, 0.01)])
def test_epsilon_decays_linearly_per_gradient_step(steps, expected):
    agent, _ = _agent(["algo.exploration.base_epsilon=0.0"])
    exploration = agent.schedules[0]
    exploration.step(steps)
    assert float(exploration.eps) == pytest.approx(expected, abs=1e-4)
    assert agent.metrics()["epsilon"] == pytest.approx(expected, abs=1e-4)


def test_exploration_floor_gives_the_tutorials_random_action_rate():
    agent, env = _agent(["algo.exploration.base_epsilon=0.1"])
    agent.schedules[0].step(30_000)  # eps(t) at its end value 0.01
    assert agent.metrics()["epsilon"] == pytest.approx(0.01 + 0.99 * 0.1, abs=1e-5)
    # Measured: how often the collect policy departs from the greedy action (a random action equals
    # the greedy one a third of the time, so departures happen at 2/3 of the random rate).
    td = env.reset().expand(20_000).clone()
    torch.manual_seed(0)
    with torch.no_grad():
        greedy = agent.policy(td.clone())["action"]
        acted = agent.collect_policy(td.clone())["action"]
    rate = (greedy != acted).float().mean().item()
    assert rate == pytest.approx((0.01 + 0.99 * 0.1) * 2 / 3, abs=0.01)


def test_keras_variance_scaling_statistics():
    torch.manual_seed(0)
    layer = torch.nn.Linear(400, 300)
    keras_variance_scaling_(layer, scale=2.0)
    std = math.sqrt(2.0 / 400)
    w = layer.weight.detach()
    assert w.std().item() == pytest.approx(std, rel=0.02)  # Keras rescales so the truncated std is exact
    assert w.abs().max().item() <= 2 * std / 0.87962566103423978 + 1e-6  # truncated at 2 raw std
    assert (layer.bias == 0).all()


def test_tf_agents_q_network_init():
    torch.manual_seed(0)
    net = mlp(2, 3, [100, 50])
    init_tf_agents_q_network(net)
    hidden, out = net[2], net[4]
    assert hidden.weight.std().item() == pytest.approx(math.sqrt(2.0 / 100), rel=0.05)
    assert out.weight.abs().max().item() <= 0.03 and out.weight.abs().max().item() > 0.02
    assert torch.allclose(out.bias, torch.full((3,), -0.2))
    agent, _ = _agent()
    q = agent.policy.module[0].module  # the QValueActor's network got the same init
    assert torch.allclose(q[-1].bias, torch.full((3,), -0.2))


def test_replay_buffer_evicts_oldest_first_at_capacity():
    agent, _ = _agent(["algo.buffer_size=10", "algo.batch_size=4", "algo.updates_per_batch=4"])
    rb = agent.replay_buffer
    for start in range(0, 15, 5):
        rb.extend(TensorDict({"observation": torch.arange(start, start + 5).float()[:, None].expand(5, 2)}, [5]))
    assert len(rb) == 10
    stored = sorted(rb[:]["observation"][:, 0].long().tolist())
    assert stored == list(range(5, 15))  # 0..4 were written first and overwritten first
    # One draw holds all of an iteration's minibatches: 4 updates x batch 4 (the trainer chunks it).
    assert agent.updates_per_batch == 4 and rb.sample()["observation"].shape == (16, 2)


def test_dqn_refuses_continuous_actions():
    from rlpipe.agent import ConfigError

    cfg = compose_config(["env=mountaincar", "env.num_envs=1", "env.name=MountainCarContinuous-v0",
                          "env.backend=gymnasium", "env.reward_shaping=null", "env.max_episode_steps=999"])
    env = make_env(cfg.env, train=True, seed=0)
    with pytest.raises(ConfigError, match="discrete action space"):
        make_agent(cfg.algo, env, iterations=10)


def _online_and_target(loss):
    online = loss.value_network_params.flatten_keys()
    target = loss.target_value_network_params.flatten_keys()
    key = next(k for k in online.keys() if k.endswith("weight"))
    return online[key], target[key]


def test_hard_target_update_replaces_the_target_every_period():
    agent, _ = _agent(["algo.target_update.period=3"])
    online, target = _online_and_target(agent.loss)
    with torch.no_grad():
        online.add_(1.0)  # as if trained
    for _ in range(2):
        agent.target_updater.step()
        assert not torch.equal(online, target)
    agent.target_updater.step()
    assert torch.equal(online, target)  # replaced on the 3rd gradient step


def test_soft_target_update_moves_by_tau():
    agent, _ = _agent(["algo.target_update.tau=0.25"])
    online, target = _online_and_target(agent.loss)
    with torch.no_grad():
        online.add_(1.0)
    before = target.clone()
    agent.target_updater.step()
    torch.testing.assert_close(target, before + 0.25 * (online - before))


@pytest.mark.parametrize("seeds", [None, [0, 1]])
def test_dueling_heads_give_q_as_value_plus_centred_advantage(seeds):
    from hydra.utils import get_method

    from rlpipe.networks import DuelingQNetwork

    cfg = compose_config(["algo=dqn", "env=cartpole", "algo.q_network.dueling=true"])
    env = make_env(cfg.env, train=True, seed=0)
    agent = get_method(cfg.algo.builder)(cfg.algo, env, iterations=10, seeds=seeds)
    net = next(m for m in agent.policy.modules() if isinstance(m, DuelingQNetwork))
    obs = torch.randn(2 * 5, 4)  # member-major when stacked
    q = net(obs)
    value = net.value(net.trunk(obs))
    assert q.shape == (10, 2)
    torch.testing.assert_close(q.mean(-1, keepdim=True), value)  # the advantages average to zero
    plain = get_method(cfg.algo.builder)(compose_config(["algo=dqn", "env=cartpole"]).algo, env, iterations=10)
    assert not any(isinstance(m, DuelingQNetwork) for m in plain.policy.modules())  # off by default

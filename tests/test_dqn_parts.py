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


def test_replay_draws_gather_the_same_rows_as_torchrls_storage():
    """TransitionStorage reads rows with index_select; TorchRL's LazyTensorStorage with indexing.
    The same indices give the same rows, partly filled and after the writes wrapped around."""
    from torchrl.data import LazyTensorStorage

    from rlpipe.replay import TransitionStorage

    ours, torchrls = TransitionStorage(50), LazyTensorStorage(50)
    g = torch.Generator().manual_seed(0)
    for rows in (30, 40):  # 30 rows, then 70: the last 20 overwrite the first
        batch = TensorDict({"observation": torch.randn(rows, 2, generator=g),
                            "action": torch.randint(0, 3, (rows,), generator=g),
                            "next": {"done": torch.rand(rows, 1, generator=g) < 0.5}}, [rows])
        for storage in (ours, torchrls):
            cursor = (torch.arange(rows) + (30 if rows == 40 else 0)) % 50
            storage.set(cursor, batch)
        index = torch.randint(0, len(ours), (64,), generator=g)
        assert len(ours) == len(torchrls)
        assert (ours.get(index) == torchrls.get(index)).all()
    assert ours.get(slice(0, 5))["action"].tolist() == torchrls.get(slice(0, 5))["action"].tolist()


def test_dqn_refuses_continuous_actions():
    """The registry's make_agent asks DQN's spec which action spaces it takes."""
    from rlpipe.algos import make_agent
    from rlpipe.errors import ConfigError

    cfg = compose_config(["env=mountaincar", "env.num_envs=1", "env.name=MountainCarContinuous-v0",
                          "env.backend=gymnasium", "env.reward_shaping=null", "env.max_episode_steps=999"])
    env = make_env(cfg.env, train=True, seed=0)
    with pytest.raises(ConfigError, match="algo=dqn needs a discrete action space; this env's actions are continuous"):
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
    from rlpipe.algos import make_agent
    from rlpipe.networks import DuelingQNetwork

    cfg = compose_config(["algo=dqn", "env=cartpole", "algo.q_network.dueling=true"])
    env = make_env(cfg.env, train=True, seed=0)
    agent = make_agent(cfg.algo, env, iterations=10, seeds=seeds)
    net = next(m for m in agent.policy.modules() if isinstance(m, DuelingQNetwork))
    obs = torch.randn(2 * 5, 4)  # member-major when stacked
    q = net(obs)
    value = net.value(net.trunk(obs))
    assert q.shape == (10, 2)
    torch.testing.assert_close(q.mean(-1, keepdim=True), value)  # the advantages average to zero
    plain = make_agent(compose_config(["algo=dqn", "env=cartpole"]).algo, env, iterations=10)
    assert not any(isinstance(m, DuelingQNetwork) for m in plain.policy.modules())  # off by default


def _random_rollout(env, steps: int, tensordict=None):
    return env.rollout(steps, break_when_any_done=False, auto_reset=tensordict is None, tensordict=tensordict)


def _expected_n_step(raw, n: int, gamma: float):
    """Hand-computed n-step transitions of one [copies, time] rollout, flat and copy-major: for each
    step t whose n-step window (or episode end) lies inside the rollout."""
    rows = []
    copies, steps = raw.shape
    for c in range(copies):
        for t in range(steps):
            ret, k = 0.0, 0
            while True:
                ret += gamma ** k * raw["next", "reward"][c, t + k].item()
                k += 1
                if raw["next", "done"][c, t + k - 1] or k == n or t + k == steps:
                    break
            if t + k == steps and k < n and not raw["next", "done"][c, t + k - 1]:
                continue  # its window runs past the rollout
            end = t + k - 1
            rows.append((raw["observation"][c, t], ret, k, raw["next", "observation"][c, end],
                         raw["next", "terminated"][c, end].item()))
    return rows


@pytest.mark.parametrize("members", [1, 2])
def test_n_step_transitions_equal_hand_computed_returns(members):
    """CartPole's random episodes end within tens of steps: windows are cut by terminations, and
    after one they must not bootstrap. Two batches: the first one's last steps wait for the second."""
    from rlpipe.replay import transition_replay_buffer

    n, gamma, steps = 3, 0.9, 40
    cfg = compose_config(["algo=dqn", "env=cartpole", f"env.num_envs={2 * members}"])
    env = make_env(cfg.env, train=True, seed=0)
    first = _random_rollout(env, steps)
    second = _random_rollout(env, steps, tensordict=first[..., -1]["next"].exclude("reward", "done", "terminated",
                                                                                    "truncated"))
    raw = torch.cat([first, second], -1)
    buffer = transition_replay_buffer(800, 8, 1, members, "cpu", env, n_steps=n, gamma=gamma)
    assert buffer.extend(first).numel() == 0  # all of it waits: its last n steps need the next batch
    buffer.extend(second)
    stored = buffer[:]
    # Stored: the first batch's steps of every copy (member-major), in collection order.
    copies = raw.shape[0]
    want = [r for c in range(copies) for r in _expected_n_step(raw[c:c + 1], n, gamma)[:steps]]
    assert len(stored) == copies * steps == len(want)
    assert (stored["steps_to_next_obs"] > 1).any() and (stored["steps_to_next_obs"] < n).any()
    assert stored["next", "terminated"].any()
    for i, (obs, ret, k, next_obs, terminated) in enumerate(want):
        torch.testing.assert_close(stored["observation"][i], obs)
        assert stored["next", "reward"][i].item() == pytest.approx(ret, rel=1e-6)
        assert stored["steps_to_next_obs"][i].item() == k
        torch.testing.assert_close(stored["next", "observation"][i], next_obs)
        assert stored["next", "terminated"][i].item() == terminated


def test_n_step_dqn_target_is_the_n_step_return_plus_gamma_n_times_the_target_q():
    agent, env = _agent(["algo=dqn", "env=cartpole", "env.num_envs=2", "algo.n_steps=3", "algo.gamma=0.9"])
    first = _random_rollout(env, 30)
    agent.replay_buffer.extend(agent.postproc(first) if agent.postproc else first)
    agent.replay_buffer.extend(_random_rollout(env, 30, tensordict=first[..., -1]["next"].exclude(
        "reward", "done", "terminated", "truncated")))
    rows = agent.replay_buffer[:]
    target = agent.loss.value_estimator.value_estimate(rows.clone()).squeeze(-1)
    with torch.no_grad(), agent.loss.target_value_network_params.to_module(agent.loss.value_network):
        next_q = agent.loss.value_network(rows["next"].clone())["action_value"].max(-1).values
    k = rows["steps_to_next_obs"].squeeze(-1).float()
    alive = (~rows["next", "terminated"].squeeze(-1)).float()
    torch.testing.assert_close(target, rows["next", "reward"].squeeze(-1) + 0.9 ** k * alive * next_q)
    assert (k == 3).any() and (alive == 0).any()


def test_n_step_window_survives_a_checkpoint(tmp_path):
    """The steps waiting for their window's end are part of the buffer's state: a buffer restored
    from a checkpoint (read back with weights_only) writes what the original writes next."""
    from rlpipe.replay import transition_replay_buffer

    cfg = compose_config(["algo=dqn", "env=cartpole", "env.num_envs=2"])
    env = make_env(cfg.env, train=True, seed=0)
    batches = [_random_rollout(env, 4)]
    for _ in range(3):
        batches.append(_random_rollout(env, 4, tensordict=batches[-1][..., -1]["next"].exclude(
            "reward", "done", "terminated", "truncated")))
    original = transition_replay_buffer(100, 4, 1, 1, "cpu", env, n_steps=5, gamma=0.9)
    for b in batches[:2]:
        original.extend(b)
    torch.save(original.state_dict(), tmp_path / "rb.pt")
    restored = transition_replay_buffer(100, 4, 1, 1, "cpu", env, n_steps=5, gamma=0.9)
    restored.load_state_dict(torch.load(tmp_path / "rb.pt", weights_only=True))
    for b in batches[2:]:
        original.extend(b)
        restored.extend(b)
    assert len(original) == len(restored) == 2 * 2 * 4  # held back: 2 batches of 4 steps cover n = 5
    assert (original[:] == restored[:]).all()


def test_c51_acts_on_the_expected_return_and_its_loss_is_the_cross_entropy_to_the_projected_target():
    """A terminal transition with reward 1.3 on the support -2, -1, 0, 1, 2: the target puts 0.7 on
    atom 1 and 0.3 on atom 2 (its L2 projection); the loss is -sum m log p(s, a)."""
    cfg = compose_config(["algo=dqn", "env=cartpole", "algo.double_dqn=true", "algo.distributional.enabled=true",
                          "algo.distributional.atoms=5", "algo.distributional.v_min=-2", "algo.distributional.v_max=2"])
    env = make_env(cfg.env, train=True, seed=0)
    agent = make_agent(cfg.algo, env, iterations=10)
    obs = torch.randn(3, 4, generator=torch.Generator().manual_seed(0))
    acted = agent.policy(TensorDict({"observation": obs}, [3]))
    log_p = acted["action_value"]  # [3, atoms, actions], log-probabilities over the atoms
    assert log_p.shape == (3, 5, 2)
    torch.testing.assert_close(log_p.exp().sum(1), torch.ones(3, 2))
    expected_q = (log_p.exp() * torch.linspace(-2, 2, 5).view(1, 5, 1)).sum(1)
    assert torch.equal(acted["action"], expected_q.argmax(-1))

    # Two rows (TorchRL reads a trailing dim of 1 as the action's own): both terminal, reward 1.3.
    batch = TensorDict({"observation": obs[:2], "action": torch.tensor([1, 0]), "next": {
        "observation": obs[1:3], "reward": torch.full((2, 1), 1.3), "terminated": torch.ones(2, 1, dtype=torch.bool),
        "truncated": torch.zeros(2, 1, dtype=torch.bool), "done": torch.ones(2, 1, dtype=torch.bool)}}, [2])
    loss = agent.loss(batch)["loss"]
    m = torch.tensor([0.0, 0.0, 0.0, 0.7, 0.3])
    expected = torch.stack([-(m * log_p[0, :, 1]).sum(), -(m * log_p[1, :, 0]).sum()])
    torch.testing.assert_close(loss, expected, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("seeds", [None, [0, 1]])
def test_noisy_nets_act_with_noise_evaluate_on_the_means_and_redraw_after_each_step(seeds):
    from torchrl.envs import ExplorationType, set_exploration_type

    from rlpipe.update import make_update

    cfg = compose_config(["algo=dqn", "env=cartpole", "env.num_envs=2", "algo.q_network.noisy=true",
                          "algo.batch_size=8"])
    env = make_env(cfg.env, train=True, seed=seeds or 0)
    agent = make_agent(cfg.algo, env, iterations=10, seeds=seeds)
    members = len(seeds or [0])
    obs = TensorDict({"observation": torch.randn(members * 6, 4, generator=torch.Generator().manual_seed(1))},
                     [members * 6])
    from torchrl.modules import reset_noise

    def q_values(mode):
        with set_exploration_type(mode):
            return agent.policy(obs.clone())["action_value"]

    before = {mode: q_values(mode) for mode in (ExplorationType.RANDOM, ExplorationType.DETERMINISTIC)}
    agent.policy.apply(reset_noise)
    # Collection (RANDOM) acts on the noisy weights, evaluation (DETERMINISTIC) on their means.
    assert not torch.allclose(q_values(ExplorationType.RANDOM), before[ExplorationType.RANDOM])
    assert torch.equal(q_values(ExplorationType.DETERMINISTIC), before[ExplorationType.DETERMINISTIC])
    assert not torch.allclose(before[ExplorationType.RANDOM], before[ExplorationType.DETERMINISTIC])
    noisy = [m for m in agent.policy.modules() if hasattr(m, "weight_sigma")]
    for _ in range(4):
        agent.replay_buffer.extend(agent.postproc(env.rollout(4, break_when_any_done=False)))
    noise, sigma = noisy[0].weight_epsilon.clone(), noisy[0].weight_sigma.detach().clone()
    minibatch = next(iter(agent.minibatches(None)))
    make_update(agent, compile=False)(minibatch)
    agent.after_update(minibatch)
    assert not torch.equal(noisy[0].weight_sigma, sigma)  # the noise scale is learned (the loss ran with noise)
    assert not torch.equal(noisy[0].weight_epsilon, noise)  # and the noise redrawn


@pytest.mark.parametrize("overrides", [[], ["env.backend=gymnasium"], ["algo.exploration.base_epsilon=0.0"],
                                       ["algo.distributional.enabled=true"]])
@pytest.mark.parametrize("seeds", [None, [0, 1, 2]])
def test_the_collect_policy_acts_as_torchrls_q_actor_and_egreedy_sequence(overrides, seeds):
    """EpsilonGreedyQPolicy's fused forward gives the same actions, Q-values and random draws as
    TensorDictSequential(QValueActor, EGreedyModule...) on the same modules, exploring or greedy."""
    from tensordict.nn import TensorDictSequential
    from torchrl.envs import ExplorationType, set_exploration_type

    cfg = compose_config(["env.num_envs=8", *overrides])
    env = make_env(cfg.env, train=True, seed=[0] if seeds is None else seeds)
    agent = make_agent(cfg.algo, env, iterations=1000, seeds=seeds)
    ours = agent.collect_policy
    torchrls = TensorDictSequential(*ours.module)
    assert ours.fused == (not cfg.algo.distributional.enabled)  # C51's actor runs TorchRL's modules
    td = env.reset()
    for step in range(6):
        agent.schedules[0].step(5_000)  # epsilon 1.0 -> 0.8 -> ... -> 0.01
        td["observation"] = td["observation"] + 0.01 * step
        for mode in (ExplorationType.RANDOM, ExplorationType.DETERMINISTIC):
            outs = []
            for policy in (ours, torchrls):
                torch.manual_seed(step)
                with torch.no_grad(), set_exploration_type(mode):
                    outs.append(policy(td.clone()).select("action", "action_value"))
            assert (outs[0] == outs[1]).all(), (step, mode)

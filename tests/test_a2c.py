"""A2C: returns and advantages, the Gaussian actor, worker-count invariance, and learning CartPole."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from conftest import compose_config
from rlpipe.algos.a2c import make_agent
from rlpipe.envs import make_env
from rlpipe.trainer import make_update


def _agent(env_name="cartpole", overrides=()):
    cfg = compose_config(["algo=a2c", f"env={env_name}", "env.num_envs=1", *overrides])
    env = make_env(cfg.env, train=True, seed=0)
    return make_agent(cfg.algo, env, total_updates=10), env, cfg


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
    sum(v for k, v in losses.items() if k.startswith("loss")).backward()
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
    # ...and as much data from one worker (1 x 64) gives an update of the same form and size.
    one = _grads(agent, _fixed_segment(1, 64))
    assert one.shape == together.shape and torch.isfinite(one).all()


def test_a2c_update_runs_through_the_trainers_update_step():
    agent, _, _ = _agent()
    update = make_update(agent, compile=False)
    before = [p.detach().clone() for p in agent.loss.parameters()]
    loss = update(_fixed_segment(2, 32))
    assert torch.isfinite(loss)
    assert any(not torch.equal(b, p) for b, p in zip(before, agent.loss.parameters(), strict=True))


def test_actor_that_does_not_fit_the_action_space_is_refused():
    from rlpipe.agent import ConfigError

    with pytest.raises(ConfigError, match="does not fit this env's discrete actions"):
        _agent("cartpole", ["algo.actor.distribution=normal"])
    with pytest.raises(ConfigError, match="does not fit this env's continuous actions"):
        _agent("lunarlander_continuous", ["algo.actor.distribution=categorical"])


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

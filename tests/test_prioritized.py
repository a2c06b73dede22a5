"""Prioritized replay (rlpipe/prioritized.py): the sum trees, proportional draws per member, the
importance weights, and the priorities a DQN gradient step writes back."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from conftest import compose_config
from rlpipe.prioritized import PrioritizedMemberSampler, SumTrees


def test_sum_trees_find_the_leaf_whose_cumulative_range_holds_the_mass():
    g = torch.Generator().manual_seed(0)
    trees = SumTrees(members=3, leaves=1000)
    values = torch.rand(3, 1000, generator=g, dtype=torch.float64)
    trees.set(torch.arange(1000).expand(3, -1), values)
    trees.set(torch.tensor([[5, 5], [0, 999], [17, 3]]), torch.tensor([[2.0, 2.0], [0.0, 4.0], [1.5, 0.25]],
                                                                       dtype=torch.float64))
    values[0, 5], values[1, 0], values[1, 999], values[2, 17], values[2, 3] = 2.0, 0.0, 4.0, 1.5, 0.25
    torch.testing.assert_close(trees.total(), values.sum(1))
    mass = torch.rand(3, 500, generator=g, dtype=torch.float64) * values.sum(1, keepdim=True)
    expected = torch.searchsorted(values.cumsum(1), mass, right=True)
    assert torch.equal(trees.find(mass), expected)
    assert (trees.find(mass)[1] != 0).all()  # a zero-priority leaf is never found


def _buffer(members, capacity=64, alpha=1.0, beta=0.5):
    sampler = PrioritizedMemberSampler(members, capacity * members, alpha=alpha, beta=beta)
    rb = TensorDictReplayBuffer(storage=LazyTensorStorage(capacity * members), sampler=sampler,
                                batch_size=4000 * members)
    return rb, sampler


@pytest.mark.parametrize("members", [1, 2])
def test_draws_are_proportional_to_priority_within_each_member_with_normalised_importance_weights(members):
    rb, sampler = _buffer(members)
    rows = 8  # each write: 8 rows of member 0, then 8 of member 1
    for block in range(4):
        member = torch.arange(members).repeat_interleave(rows)
        slot = block * rows + torch.arange(rows).repeat(members)
        rb.extend(TensorDict({"member": member, "slot": slot}, [rows * members]))
    assert (sampler.trees.total() == 32).all()  # new rows: the highest priority so far (1)
    # Member k's slot j gets priority (j % 4 + 1) * (k + 1): within a member, 1:2:3:4.
    every = torch.arange(32 * members)
    stored = rb[every]
    rb.update_priority(every, (stored["slot"] % 4 + 1) * (stored["member"] + 1) - 1e-6)
    torch.manual_seed(0)
    draw = rb.sample()
    assert draw.shape == (4000 * members,)
    for k in range(members):
        mine = draw[k * 4000:(k + 1) * 4000]
        assert (mine["member"] == k).all()  # each member reads only its own rows
        freq = torch.bincount(mine["slot"] % 4, minlength=4).double() / 4000
        torch.testing.assert_close(freq, torch.tensor([0.1, 0.2, 0.3, 0.4], dtype=torch.float64), atol=0.02, rtol=0)
        # w = (N P(i))^-beta / max w: the least likely rows weigh 1
        p = (mine["slot"] % 4 + 1).double() / 80
        w = (32 * p) ** -0.5
        torch.testing.assert_close(mine["priority_weight"].double(), w / w.max(), rtol=1e-5, atol=1e-6)
    assert sampler.max_priority.tolist() == pytest.approx([4.0 * (k + 1) for k in range(members)])


def test_a_dqn_step_writes_each_drawn_rows_abs_td_error_back_as_its_priority():
    from rlpipe.algos.dqn import make_agent
    from rlpipe.envs import make_env
    from rlpipe.update import make_update

    cfg = compose_config(["algo=dqn", "env=cartpole", "env.num_envs=2", "algo.prioritized_replay.enabled=true",
                          "algo.prioritized_replay.alpha=0.5", "algo.batch_size=16", "algo.buffer_size=64"])
    env = make_env(cfg.env, train=True, seed=[0, 1], num_envs=2)
    agent = make_agent(cfg.algo, env, iterations=100, seeds=[0, 1])
    for _ in range(8):
        agent.replay_buffer.extend(agent.postproc(env.rollout(4, break_when_any_done=False)))
    sampler = agent.replay_buffer.sampler
    before = sampler.trees.nodes.clone()
    minibatch = next(iter(agent.minibatches(None)))
    weights = minibatch["priority_weight"]
    assert weights.shape == (32,) and weights.max() == 1 and (weights > 0).all()
    update = make_update(agent, compile=False)
    update(minibatch)
    agent.after_update(minibatch)
    delta = minibatch["td_error"].sqrt().reshape(-1).double()
    member, slot = sampler._member_and_slot(minibatch["index"])
    got = sampler.trees.leaf(slot.reshape(2, -1)).reshape(-1)
    # a row drawn twice holds one of its (equal) values
    torch.testing.assert_close(got, (delta + 1e-6).pow(0.5), rtol=1e-6, atol=1e-9)
    changed = (sampler.trees.nodes != before)[:, sampler.trees.size:]
    assert changed.sum() == len(set(zip(member.tolist(), slot.tolist(), strict=True)))  # only the drawn rows changed
    for _ in range(100 * cfg.algo.updates_per_batch):  # the run's gradient steps: beta reaches 1
        for schedule in agent.schedules:
            schedule.step()
    assert sampler.beta.item() == pytest.approx(1.0)


def test_priorities_survive_a_checkpoint(tmp_path):
    rb, sampler = _buffer(2)
    rb.extend(TensorDict({"x": torch.arange(16)}, [16]))
    rb.update_priority(torch.arange(16), torch.arange(16).double())
    torch.save(rb.state_dict(), tmp_path / "rb.pt")
    restored, restored_sampler = _buffer(2)
    restored.load_state_dict(torch.load(tmp_path / "rb.pt", weights_only=True))
    assert torch.equal(restored_sampler.trees.nodes, sampler.trees.nodes) and restored_sampler.rows == 8
    torch.manual_seed(0)
    a = rb.sample()
    torch.manual_seed(0)
    b = restored.sample()
    assert (a == b).all()


def test_importance_weights_scale_each_rows_dqn_loss():
    from rlpipe.algos.dqn import make_agent
    from rlpipe.envs import make_env

    cfg = compose_config(["algo=dqn", "env=cartpole", "env.num_envs=2", "algo.prioritized_replay.enabled=true"])
    env = make_env(cfg.env, train=True, seed=0)
    agent = make_agent(cfg.algo, env, iterations=100)
    batch = agent.postproc(env.rollout(8, break_when_any_done=False))
    plain = agent.loss(batch.clone())["loss"]
    batch["priority_weight"] = torch.linspace(0.1, 1.0, batch.numel())
    weighted = agent.loss(batch.clone())["loss"]
    torch.testing.assert_close(weighted, plain * batch["priority_weight"])


def test_uniform_replay_unless_enabled():
    from rlpipe.algos.dqn import make_agent
    from rlpipe.envs import make_env
    from rlpipe.members import MemberSampler

    cfg = compose_config(["algo=dqn", "env=cartpole"])
    env = make_env(cfg.env, train=True, seed=[0, 1])
    agent = make_agent(cfg.algo, env, iterations=10, seeds=[0, 1])
    assert type(agent.replay_buffer.sampler) is MemberSampler and agent.after_update is None

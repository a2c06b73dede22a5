"""The replay buffer the off-policy algorithms share (DQN, SAC): a FIFO `TensorDictReplayBuffer` of
transitions, one storage for all members (rlpipe/members.py), each member writing and drawing only
its own rows."""

from __future__ import annotations

from tensordict import TensorDictBase
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from rlpipe.members import MemberSampler

# What a transition needs for a TD target; what the policy wrote while acting (Q-values, a
# distribution's parameters) is not stored.
TRANSITION_KEYS = ["observation", "action", ("next", "observation"), ("next", "reward"),
                   ("next", "terminated"), ("next", "truncated"), ("next", "done")]


def transition_replay_buffer(capacity: int, batch_size: int, updates_per_batch: int, members: int,
                             device: str) -> TensorDictReplayBuffer:
    """`capacity` and `batch_size` per member. One draw holds all of an iteration's minibatches
    (`Agent.minibatches` splits it): `batch_size x updates_per_batch` rows of each member."""
    return TensorDictReplayBuffer(
        storage=LazyTensorStorage(capacity * members, device=device),
        batch_size=batch_size * updates_per_batch * members,
        sampler=MemberSampler(members, capacity=capacity * members) if members > 1 else None)


def store_transitions(batch: TensorDictBase) -> TensorDictBase:
    """The collector's postproc: what the buffer keeps, in collection order (member-major)."""
    return batch.select(*TRANSITION_KEYS).reshape(-1)

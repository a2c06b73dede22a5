"""The seed dimension: K independent agents of one recipe trained in one process (`num_seeds=K`).

Every batch is laid out member-major along its first dim: rows [k * M, (k + 1) * M) belong to member
k (its env copies, its replay draws, its evaluation episodes). Networks hold K stacked copies of their
parameters and compute all members with one batched matmul, so TorchRL's per-call cost (the env, the
collector, the replay buffer, the loss) is paid once for all K. Nothing mixes members:

- parameters, target parameters and Adam's moments are stacked [K, ...] and Adam is elementwise;
- the loss is the sum over members of each member's mean (`member_loss`), so a member's gradient is
  exactly its solo gradient; gradient clipping is per member (`clip_grad_norm_per_member`);
- each member draws its own replay indices over its own transitions (`MemberSampler`).

With K=1 the trainer builds plain networks (`nn.Linear`), so one seed gives the same numbers
as before the seed dimension existed.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import torch
from torch import nn
from torchrl.data.replay_buffers.samplers import Sampler

from rlpipe.stacked import stack_members


def _stacked_keys(module: nn.Module) -> set[str]:
    """The state-dict keys of `module` that carry a leading member dim: the `member_parameters` of
    its stacked layers (StackedLinear's weight and bias; a module that stacks itself names its own)."""
    return {f"{name}.{p}" if name else p for name, m in module.named_modules()
            for p in getattr(m, "member_parameters", ())}


def member_state_dict(module: nn.Module, k: int) -> dict[str, torch.Tensor]:
    """Member k's state dict of a stacked module: what the same module built for one seed holds
    (copies on the CPU, so saved files load anywhere)."""
    stacked = _stacked_keys(module)
    return {key: (t[k] if key in stacked else t).detach().cpu().clone() for key, t in module.state_dict().items()}


def load_member_state_dict(module: nn.Module, k: int, state: dict[str, torch.Tensor]) -> None:
    """Writes a one-seed state dict (`member_state_dict`'s form) into member k of a stacked module."""
    stacked = _stacked_keys(module)
    with torch.no_grad():
        for key, t in module.state_dict(keep_vars=True).items():
            (t[k] if key in stacked else t).copy_(state[key])


def member_loss(loss: torch.Tensor, members: int) -> torch.Tensor:
    """Per-member means of an unreduced loss laid out member-major ([members * ..., ...] -> [members]).
    Their sum is what is minimised: each member's gradient is then its solo gradient."""
    return loss.reshape(members, -1).mean(-1)


def clip_grad_norm_per_member(params: list[torch.Tensor], max_norm: float, members: int,
                              dims: list[int] | None = None) -> torch.Tensor:
    """`torch.nn.utils.clip_grad_norm_` for each member separately (stacked parameters, the member
    dim first, or at `dims[i]` for parameter i): each member's gradient is scaled by
    min(1, max_norm / (its norm + 1e-6)), as torch scales one network's. Returns the members' norms
    before clipping."""
    if members == 1:  # torch's own: bitwise what one network's run did before the seed dimension
        return torch.nn.utils.clip_grad_norm_(params, max_norm).reshape(1)
    dims = [0] * len(params) if dims is None else dims
    grads = [(p.grad, d) for p, d in zip(params, dims, strict=True) if p.grad is not None]
    norms = torch.stack([torch.linalg.vector_norm(g.movedim(d, 0).reshape(members, -1), dim=1) for g, d in grads])
    total = torch.linalg.vector_norm(norms, dim=0)
    scale = (max_norm / (total + 1e-6)).clamp(max=1.0)
    for g, d in grads:
        g.mul_(scale.reshape(*([1] * d), members, *([1] * (g.dim() - d - 1))))
    return total


class MemberSampler(Sampler):
    """Uniform replay draws for K members over a 1-D storage that each extend fills with one
    member-major batch: `rows` transitions of member 0, then `rows` of member 1, ... So member k's
    t-th transition sits at (t // rows) * K * rows + k * rows + t % rows. Each member draws its own
    `batch_size / K` time indices (independent draws, not one index set shared by all members) and
    reads only its own transitions; the sample is member-major ([K * B]).

    TorchRL's `RandomSampler` draws over the whole storage, which would mix members. A 2-D
    [time, member] storage would do too, but TensorDict's indexing with a pair of index tensors
    costs more than a flat index, and interleaving the members in a 1-D storage costs a transposed
    copy of every batch (docs/implementation.md, "Member-major replay draws")."""

    def __init__(self, members: int, capacity: int):
        super().__init__()
        self.members, self.capacity = members, capacity
        self.rows: int | None = None  # each member's transitions per batch: set by the first batch

    def extend(self, index: torch.Tensor) -> None:
        rows = index.numel() // self.members
        if self.rows is None:
            if self.capacity % (self.members * rows):
                from rlpipe.errors import ConfigError

                raise ConfigError(f"the replay buffer's size per member ({self.capacity // self.members}) must be a "
                                  f"multiple of each member's frames per batch ({rows}) with several seeds")
            self.rows = rows
            self._offsets = (torch.arange(self.members) * rows).unsqueeze(1)
        elif rows != self.rows:
            raise RuntimeError(f"MemberSampler: a batch of {rows} transitions per member after batches of {self.rows}")

    def sample(self, storage, batch_size: int) -> tuple[Any, dict]:
        if len(storage) == 0:
            raise RuntimeError("Cannot sample from an empty storage.")
        filled = len(storage) // self.members
        t = torch.randint(0, filled, (self.members, batch_size // self.members), generator=storage._rng)
        block, within = t // self.rows, t % self.rows
        return (block * (self.members * self.rows) + self._offsets + within).reshape(-1), {}

    def _empty(self):
        pass

    def dumps(self, path):
        ...

    def loads(self, path):
        ...

    def state_dict(self) -> dict[str, Any]:
        return {}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        return


def workers_to_member_major(batch, members: int, then: Callable | None = None):
    """A worker collector's batch, [worker, K * N copies, time], as member-major [K * worker * N, time]:
    member k's segments from every worker together (each worker steps every member's copies)."""
    workers = batch.shape[0]
    out = batch.reshape(workers, members, -1, *batch.shape[2:]).transpose(0, 1).reshape(-1, *batch.shape[2:])
    return then(out) if then is not None else out


def build_members(make: Callable[[], nn.Module], seeds: list[int] | None) -> nn.Module:
    """`make()` once (one member: from the global RNG, as a one-seed run always did), or once per
    member seed with torch's RNG seeded by it, stacked: member k's initial weights are those a
    one-seed run with seed `seeds[k]` starts from, whatever the other members are."""
    if seeds is None or len(seeds) == 1:
        return make()
    copies = []
    for seed in seeds:
        with torch.random.fork_rng():
            torch.manual_seed(seed)
            copies.append(make())
    return stack_members(copies)


def split_member_draw(draw, members: int, updates: int) -> tuple:
    """One replay draw of `members x updates x batch` rows (member-major) as `updates` minibatches,
    each holding every member's own rows. Split only when there are several (each split of a
    TensorDict has a per-call cost)."""
    if updates == 1:
        return (draw,)
    return tuple(part.reshape(-1) for part in draw.reshape(members, updates, -1).unbind(1))

"""Proportional prioritized replay (Schaul et al. 2016, "Prioritized Experience Replay") in torch,
for one member or K of them (rlpipe/members.py).

Why not TorchRL's `PrioritizedSampler`: its sum trees are its C++ extension, which does not load
with torch 2.13.0 ("SumSegmentTreeFp32 is not available"; torchrl 0.14.1's wheels are built for
torch 2.14.1), and it draws over the whole storage, so members would draw each other's rows. This
sampler keeps one sum tree per member in one tensor and walks all members' trees together: each
draw and each priority update is a fixed ~4 torch ops per tree level, whatever K is.
"""

from __future__ import annotations

from typing import Any

import torch
from torchrl.data.replay_buffers.samplers import Sampler

from rlpipe.errors import ConfigError


class SumTrees:
    """K binary sum trees of `leaves` leaves each ([K, 2 * size], size a power of 2, float64 so
    that sums do not drift): node i's children are 2i and 2i + 1, leaf j is node size + j, node 1
    holds the total."""

    def __init__(self, members: int, leaves: int):
        self.size = 1 << max(0, (leaves - 1).bit_length())
        self.depth = self.size.bit_length() - 1
        self.nodes = torch.zeros(members, 2 * self.size, dtype=torch.float64)

    def total(self) -> torch.Tensor:  # [K]
        return self.nodes[:, 1]

    def leaf(self, j: torch.Tensor) -> torch.Tensor:
        return self.nodes.gather(1, j + self.size)

    def set(self, j: torch.Tensor, values: torch.Tensor) -> None:
        """Leaves j ([K, B]) <- values; then every ancestor is recomputed from its two children
        (recomputed, not incremented: a leaf set twice in one call cannot be counted twice)."""
        node = j + self.size
        self.nodes.scatter_(1, node, values)
        for _ in range(self.depth):
            node = node // 2
            self.nodes.scatter_(1, node, self.nodes.gather(1, 2 * node) + self.nodes.gather(1, 2 * node + 1))

    def find(self, mass: torch.Tensor) -> torch.Tensor:
        """For each prefix mass ([K, B], in [0, total)) the leaf whose cumulative range holds it."""
        node = torch.ones_like(mass, dtype=torch.int64)
        for _ in range(self.depth):
            left = self.nodes.gather(1, 2 * node)
            right = mass >= left
            mass = torch.where(right, mass - left, mass)
            node = 2 * node + right
        return node - self.size


class PrioritizedMemberSampler(Sampler):
    """Each member draws its own `batch_size / K` rows with probability p_i^alpha / sum_j p_j^alpha
    over its own transitions (stratified: one draw from each of B equal slices of the total mass,
    as the paper's implementation), with importance weights (N P(i))^-beta divided by the batch's
    largest (per member). New transitions get the member's highest priority so far. The storage is
    `MemberSampler`'s member-major layout; `update_priority(index, td_error)` sets p = |delta| + eps.
    `beta` is a tensor for `rlpipe.schedules.LinearAnneal` to anneal towards 1."""

    def __init__(self, members: int, capacity: int, alpha: float, beta: float, eps: float = 1e-6):
        super().__init__()
        self.members, self.capacity = members, capacity
        self.alpha, self.eps = float(alpha), float(eps)
        self.beta = torch.tensor(float(beta), dtype=torch.float64)
        self.trees = SumTrees(members, capacity // members)
        self.max_priority = torch.ones(members, dtype=torch.float64)
        self.rows: int | None = None  # each member's transitions per write (MemberSampler's layout)

    def _member_and_slot(self, index: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Storage index -> (member, that member's slot): rows are written `rows` of member 0, then of member 1, ..."""
        if self.members == 1:
            return torch.zeros_like(index), index
        block, within = index // (self.members * self.rows), index % (self.members * self.rows)
        return within // self.rows, block * self.rows + within % self.rows

    def _index(self, slot: torch.Tensor) -> torch.Tensor:  # [K, B] slots -> storage indices, member-major
        if self.members == 1:
            return slot.reshape(-1)
        members = torch.arange(self.members).unsqueeze(1)
        return ((slot // self.rows) * (self.members * self.rows) + members * self.rows + slot % self.rows).reshape(-1)

    def _set(self, index: torch.Tensor, priority: torch.Tensor) -> None:
        """Priorities (not yet raised to alpha) of storage rows `index`, grouped by member."""
        member, slot = self._member_and_slot(index.reshape(-1).long().cpu())  # the trees live on the CPU
        order = torch.argsort(member, stable=True)  # every write and every draw holds each member's rows equally
        slot, priority = slot[order].reshape(self.members, -1), priority.reshape(-1)[order].reshape(self.members, -1)
        self.max_priority = torch.maximum(self.max_priority, priority.amax(1))
        self.trees.set(slot, priority.pow(self.alpha))

    def extend(self, index: torch.Tensor) -> None:
        rows = index.numel() // self.members
        if self.rows is None:
            if self.members > 1 and self.capacity % (self.members * rows):
                raise ConfigError(f"the replay buffer's size per member ({self.capacity // self.members}) must be a "
                                  f"multiple of each member's frames per batch ({rows}) with several seeds")
            self.rows = rows
        member, _ = self._member_and_slot(index.reshape(-1).cpu())
        self._set(index, self.max_priority[member])

    def add(self, index: int) -> None:
        self.extend(torch.as_tensor([index]))

    def sample(self, storage, batch_size: int) -> tuple[torch.Tensor, dict[str, Any]]:
        if len(storage) == 0:
            raise RuntimeError("Cannot sample from an empty storage.")
        per_member, filled = batch_size // self.members, len(storage) // self.members
        total = self.trees.total().unsqueeze(1)
        u = torch.rand(self.members, per_member, dtype=torch.float64, generator=storage._rng)
        mass = (torch.arange(per_member, dtype=torch.float64) + u) / per_member * total
        slot = self.trees.find(mass).clamp_(max=filled - 1)  # rounding may walk past the last filled leaf
        probability = self.trees.leaf(slot) / total
        weight = (filled * probability).pow(-self.beta)
        weight = weight / weight.amax(1, keepdim=True)
        return self._index(slot), {"priority_weight": weight.to(torch.float32).reshape(-1)}

    def update_priority(self, index: torch.Tensor, priority: torch.Tensor, *, storage=None) -> None:
        self._set(index, priority.detach().abs().to("cpu", torch.float64).reshape(-1) + self.eps)

    def _empty(self) -> None:
        self.trees.nodes.zero_()
        self.max_priority.fill_(1.0)
        self.rows = None

    def dumps(self, path):
        raise NotImplementedError("saved with the agent's state dict (rlpipe.agent.Agent.state_dict)")

    def loads(self, path):
        raise NotImplementedError("loaded with the agent's state dict (rlpipe.agent.Agent.load_state_dict)")

    def state_dict(self) -> dict[str, Any]:
        return {"nodes": self.trees.nodes.clone(), "max_priority": self.max_priority.clone(), "rows": self.rows,
                "beta": self.beta.clone()}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        self.trees.nodes.copy_(state_dict["nodes"])
        self.max_priority.copy_(state_dict["max_priority"])
        self.rows = state_dict["rows"]
        self.beta.copy_(state_dict["beta"])

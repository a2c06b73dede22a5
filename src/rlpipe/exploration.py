"""Exploration: where epsilon is decayed, and DQN's epsilon-greedy collection policy."""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictSequential
from torchrl.data import Categorical
from torchrl.envs.utils import ExplorationType, exploration_type
from torchrl.modules import EGreedyModule, QValueActor, QValueModule


def linear_schedule(start: float, end: float, duration: int, t: int) -> float:
    """`start` at t=0, linearly to `end` at t=duration, `end` afterwards."""
    return end + (start - end) * max(0.0, 1.0 - t / duration)


class LinearEGreedyModule(EGreedyModule):
    """TorchRL's `EGreedyModule` with epsilon computed from the step count.

    The parent's `step()` subtracts a float32 increment per call, which drifts (0.50528 instead of
    0.505 after 12,500 of 25,000 steps); here epsilon is `linear_schedule(...)` of a stored counter,
    which also makes the schedule part of the state dict.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.register_buffer("steps", torch.zeros((), dtype=torch.int64))

    def step(self, frames: int = 1) -> None:
        self.steps.add_(frames)  # in place: `+=` on a buffer goes through Module.__setattr__ every call
        eps = linear_schedule(float(self.eps_init), float(self.eps_end), self.annealing_num_steps, int(self.steps))
        self.eps.fill_(eps)


class EpsilonGreedyQPolicy(TensorDictSequential):
    """DQN's collection policy: TorchRL's `QValueActor` followed by its epsilon-greedy layers, as
    `TensorDictSequential(q_actor, *explorers)` is, with the same submodules (so the same state dict)
    and the same random draws.

    Why not that sequence itself: at these sizes each TorchRL module call costs more than its maths
    (docs/implementation.md, "The fused epsilon-greedy policy"). Where the actions are categorical
    and every layer is a plain `EGreedyModule`, the forward here is the same computation in one call:
    argmax Q (QValueModule's), then per layer a uniform draw `< eps` and a `randint` over the actions
    in EGreedyModule's order. Anything else (one-hot actions, action masks, C51's actor) runs the
    sequence unchanged."""

    def __init__(self, q_actor: TensorDictSequential, *explorers: EGreedyModule):
        super().__init__(q_actor, *explorers)
        specs = [e.spec[e.action_key] for e in explorers]
        parts = list(q_actor.module)
        self.fused = (type(q_actor) is QValueActor and len(parts) == 2 and type(parts[1]) is QValueModule
                      and parts[1].action_space == "categorical" and parts[1].action_mask_key is None
                      and len(parts[0].in_keys) == 1 and list(parts[0].out_keys) == ["action_value"]
                      and all(e.action_key == "action" and e.action_mask_key is None for e in explorers)
                      and all(isinstance(s, Categorical) and s.mask is None and s.dtype == torch.long for s in specs))
        self.explorers = explorers

    def forward(self, tensordict: TensorDictBase, *args, **kwargs) -> TensorDictBase:
        if not self.fused or args or kwargs:
            return super().forward(tensordict, *args, **kwargs)
        values = self.module[0].module[0].module(tensordict.get(self.module[0].module[0].in_keys[0]))
        action = values.argmax(-1)
        chosen = values.gather(-1, action.unsqueeze(-1))
        if exploration_type() in (ExplorationType.RANDOM, None):  # where EGreedyModule explores
            for explorer in self.explorers:  # drawn where EGreedyModule draws them (its eps's, its spec's device)
                spec = explorer.spec[explorer.action_key]  # each call: a device move may replace it
                explore = torch.rand(tensordict.shape, device=explorer.eps.device) < explorer.eps
                uniform = torch.randint(0, spec.space.n, action.shape, device=spec.device, dtype=spec.dtype)
                action = torch.where(explore, uniform.to(explorer.eps.device), action)
        tensordict.update({"action_value": values, "chosen_action_value": chosen, "action": action})
        return tensordict

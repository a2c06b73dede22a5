"""Exploration schedules: where epsilon is decayed."""

from __future__ import annotations

import torch
from torchrl.modules import EGreedyModule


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
        self.steps += frames
        eps = linear_schedule(float(self.eps_init), float(self.eps_end), self.annealing_num_steps, int(self.steps))
        self.eps.fill_(eps)

"""Hyperparameters annealed over training (the learning rate goes through torch's `LinearLR`)."""

from __future__ import annotations

import torch

from rlpipe.exploration import linear_schedule


class LinearAnneal:
    """Writes `linear_schedule(start, end, steps, t)` into `value` (a loss module's buffer, e.g.
    `ClipPPOLoss.clip_epsilon`) after each `step()`; its step count is in the state dict."""

    def __init__(self, value: torch.Tensor, start: float, end: float, steps: int):
        self.value, self.start, self.end, self.steps, self.t = value, float(start), float(end), int(steps), 0

    def step(self) -> None:
        self.t += 1
        self.value.fill_(linear_schedule(self.start, self.end, self.steps, self.t))

    def state_dict(self) -> dict:
        return {"t": self.t}

    def load_state_dict(self, state: dict) -> None:
        self.t = state["t"]
        self.value.fill_(linear_schedule(self.start, self.end, self.steps, self.t))


def adam_with_decay(params, lr_end_factor: float, steps: int, **adam_kwargs) -> tuple[torch.optim.Adam, list]:
    """Every algorithm's optimizer: one fused Adam over `params` (parameters, or groups with their own
    lr), and its learning rates' linear decay to lr * `lr_end_factor` over `steps` gradient steps
    (torch's `LinearLR`; none at 1). Fused: one kernel over all parameters, not a loop over them."""
    optimizer = torch.optim.Adam(params, fused=True, **adam_kwargs)
    decay = [] if lr_end_factor == 1.0 else [torch.optim.lr_scheduler.LinearLR(optimizer, 1.0, lr_end_factor, steps)]
    return optimizer, decay

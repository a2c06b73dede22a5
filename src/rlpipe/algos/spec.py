"""What an algorithm tells the rest of the pipeline about itself: its config class, where its builder
lives, and what it can do. Config rules, the rollout and the trainer ask this, never the name.
Torch-free: composing and checking a config imports no builder (`make_agent` imports it when an
agent is built)."""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from typing import Any

ACTION_SPACES = ("discrete", "continuous")


@dataclass(frozen=True)
class AlgorithmSpec:
    name: str  # algo.name, and conf/algo/<name>.yaml
    config: type  # its config dataclass (rlpipe/settings.py `Checked`), stored as algo/<name>_schema
    builder: str  # "module:function": make_agent(cfg, env, iterations, seeds, device) -> rlpipe.agent.Agent
    # Trains on each fresh batch once, with no replay buffer: statistics that change during training
    # (env.running_norm) may normalise its inputs.
    on_policy: bool
    action_spaces: tuple[str, ...]  # of ACTION_SPACES
    compiled_rollout: bool  # collector=rollout (rlpipe/rollout.py) can collect its batches
    # Keys its config gained since runs were saved, whose default is not what the code did before the
    # key existed: the old value, so that an older run loads as it trained (config.saved_config).
    keys_added_since: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self):
        unknown = set(self.action_spaces) - set(ACTION_SPACES)
        if unknown or not self.action_spaces:
            raise ValueError(f"{self.name}: action_spaces must be some of {ACTION_SPACES}, not {self.action_spaces}")
        if self.config().name != self.name:
            raise ValueError(f"{self.name}: its config's name is {self.config().name!r}")

    def builder_function(self):
        """Its make_agent, imported now (the builder's module imports torch and TorchRL)."""
        module, _, function = self.builder.partition(":")
        return getattr(importlib.import_module(module), function)

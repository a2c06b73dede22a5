"""PPO with clipped objective: `config.py` holds `PPOConfig`, `agent.py` builds the agent (torch; imported when
it is used: `rlpipe.algos.ppo.make_agent` still finds it)."""

from __future__ import annotations

import importlib

from rlpipe.algos.ppo.config import PPOConfig
from rlpipe.algos.spec import AlgorithmSpec

SPEC = AlgorithmSpec(name="ppo", config=PPOConfig, builder="rlpipe.algos.ppo.agent:make_agent",
                     on_policy=True, action_spaces=("discrete", "continuous"),
                     compiled_rollout=True,
                     keys_added_since={"algo.actor.num_cells": [128, 64, 32], "algo.actor.lr": 5.0e-5,
                                       "algo.actor.activation": "relu", "algo.critic.num_cells": [128, 64],
                                       "algo.critic.lr": 1.0e-2, "algo.critic.activation": "relu"})


def __getattr__(attribute: str):
    # The builder's names (make_agent, its loss classes) at their old path, without importing torch here.
    if attribute.startswith("__"):
        raise AttributeError(attribute)
    return getattr(importlib.import_module("rlpipe.algos.ppo.agent"), attribute)

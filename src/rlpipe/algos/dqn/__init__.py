"""DQN and its family up to Rainbow: `config.py` holds `DQNConfig`, `agent.py` builds the agent (torch; imported when
it is used: `rlpipe.algos.dqn.make_agent` still finds it)."""

from __future__ import annotations

import importlib

from rlpipe.algos.dqn.config import DQNConfig
from rlpipe.algos.spec import AlgorithmSpec

SPEC = AlgorithmSpec(name="dqn", config=DQNConfig, builder="rlpipe.algos.dqn.agent:make_agent",
                     on_policy=False, action_spaces=("discrete",),
                     compiled_rollout=False,
                     keys_added_since={"algo.lr_end_factor": 1.0, "algo.double_dqn": False})


def __getattr__(attribute: str):
    # The builder's names (make_agent, its loss classes) at their old path, without importing torch here.
    if attribute.startswith("__"):
        raise AttributeError(attribute)
    return getattr(importlib.import_module("rlpipe.algos.dqn.agent"), attribute)

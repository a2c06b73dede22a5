"""synchronous A2C: `config.py` holds `A2CConfig`, `agent.py` builds the agent (torch; imported when
it is used: `rlpipe.algos.a2c.make_agent` still finds it)."""

from __future__ import annotations

import importlib

from rlpipe.algos.a2c.config import A2CConfig
from rlpipe.algos.spec import AlgorithmSpec

SPEC = AlgorithmSpec(name="a2c", config=A2CConfig, builder="rlpipe.algos.a2c.agent:make_agent",
                     on_policy=True, action_spaces=("discrete", "continuous"),
                     compiled_rollout=True)


def __getattr__(attribute: str):
    # The builder's names (make_agent, its loss classes) at their old path, without importing torch here.
    if attribute.startswith("__"):
        raise AttributeError(attribute)
    return getattr(importlib.import_module("rlpipe.algos.a2c.agent"), attribute)

"""TD3 (and DDPG as its config): `config.py` holds `TD3Config`, `agent.py` builds the agent (torch; imported when
it is used: `rlpipe.algos.td3.make_agent` still finds it)."""

from __future__ import annotations

import importlib

from rlpipe.algos.spec import AlgorithmSpec
from rlpipe.algos.td3.config import TD3Config

SPEC = AlgorithmSpec(name="td3", config=TD3Config, builder="rlpipe.algos.td3.agent:make_agent",
                     on_policy=False, action_spaces=("continuous",),
                     compiled_rollout=False)


def __getattr__(attribute: str):
    # The builder's names (make_agent, its loss classes) at their old path, without importing torch here.
    if attribute.startswith("__"):
        raise AttributeError(attribute)
    return getattr(importlib.import_module("rlpipe.algos.td3.agent"), attribute)

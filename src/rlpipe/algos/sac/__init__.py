"""SAC: `config.py` holds `SACConfig`, `agent.py` builds the agent (torch; imported when
it is used: `rlpipe.algos.sac.make_agent` still finds it)."""

from __future__ import annotations

import importlib

from rlpipe.algos.sac.config import SACConfig
from rlpipe.algos.spec import AlgorithmSpec

SPEC = AlgorithmSpec(name="sac", config=SACConfig, builder="rlpipe.algos.sac.agent:make_agent",
                     on_policy=False, action_spaces=("continuous",),
                     compiled_rollout=False, keys_added_since={"algo.frames_per_batch": 1, "algo.updates_per_batch": 1})


def __getattr__(attribute: str):
    # The builder's names (make_agent, its loss classes) at their old path, without importing torch here.
    if attribute.startswith("__"):
        raise AttributeError(attribute)
    return getattr(importlib.import_module("rlpipe.algos.sac.agent"), attribute)

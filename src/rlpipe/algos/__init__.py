"""One module per algorithm, each a `make_agent(cfg, env, iterations, seeds=None, device="cpu") -> Agent`
that builds the parts the generic trainer drives (rlpipe/agent.py), configured by its dataclass in
rlpipe/schema.py (`conf/algo/<name>.yaml` names it).

`ALGORITHMS` is the trainer's one joint to them: `algo.name` selects the builder here. A new
algorithm is a module with its `make_agent`, its config class in `schema.ALGO_SCHEMAS`, a line
below, and `conf/algo/<name>.yaml` naming the schema (tests/test_config_homes.py checks that the
registries and conf/algo/ name the same algorithms; docs/architecture.md "Adding an algorithm").
"""

from __future__ import annotations

from collections.abc import Callable

from omegaconf import DictConfig
from torchrl.envs import EnvBase

from rlpipe.agent import Agent
from rlpipe.algos import a2c, dqn, ppo, sac, td3
from rlpipe.errors import ConfigError

ALGORITHMS: dict[str, Callable[..., Agent]] = {
    "dqn": dqn.make_agent,
    "a2c": a2c.make_agent,
    "ppo": ppo.make_agent,
    "sac": sac.make_agent,
    "td3": td3.make_agent,
}


def make_agent(cfg: DictConfig, env: EnvBase, iterations: int, seeds: list[int] | None = None,
               device: str = "cpu") -> Agent:
    """The agent of algorithm `cfg.name` (an `algo` config), shaped by `env` (one member's), for
    `iterations` trainer iterations; `seeds`: one per member (None: one agent from the global RNG)."""
    if cfg.name not in ALGORITHMS:
        raise ConfigError(f"algo.name={cfg.name!r} is not an algorithm here: {', '.join(ALGORITHMS)}")
    return ALGORITHMS[cfg.name](cfg, env, iterations=iterations, seeds=seeds, device=device)

"""The algorithms: one package each (`rlpipe/algos/<name>/`: its config class in `config.py`, its
builder in `agent.py`, its `SPEC` in `__init__.py`), and this registry, the one list of them.

A new algorithm is one package, one line in `ALGORITHMS` (or `register(spec)` from outside the
package, e.g. a test's toy algorithm) and `conf/algo/<name>.yaml` naming `<name>_schema`
(docs/architecture.md "Adding an algorithm"). Everything else asks the spec: what it can do
(rlpipe/algos/spec.py), never its name. Importing this module imports no torch.
"""

from __future__ import annotations

from rlpipe.algos import a2c, dqn, ppo, sac, td3
from rlpipe.algos.spec import ACTION_SPACES, AlgorithmSpec
from rlpipe.errors import ConfigError
from rlpipe.settings import need, one_of

ALGORITHMS: dict[str, AlgorithmSpec] = {spec.name: spec for spec in (
    dqn.SPEC,
    a2c.SPEC,
    ppo.SPEC,
    sac.SPEC,
    td3.SPEC,
)}

__all__ = ["ACTION_SPACES", "ALGORITHMS", "AlgorithmSpec", "algorithm", "make_agent", "register"]


def algorithm(name: str) -> AlgorithmSpec:
    """The spec of `algo.name`, or one line naming those there are."""
    need(name in ALGORITHMS, "algo.name", name, one_of(*ALGORITHMS).allowed)
    return ALGORITHMS[name]


def register(spec: AlgorithmSpec) -> None:
    """Adds an algorithm from outside this package: its spec here, its config class as Hydra's
    `algo/<name>_schema` (a `conf/algo/<name>.yaml`, or a ConfigStore node, selects it)."""
    from hydra.core.config_store import ConfigStore

    if spec.name in ALGORITHMS and ALGORITHMS[spec.name] is not spec:
        raise ValueError(f"an algorithm named {spec.name!r} is registered already")
    ALGORITHMS[spec.name] = spec
    ConfigStore.instance().store(group="algo", name=f"{spec.name}_schema", node=spec.config)


def make_agent(cfg, env, iterations: int, seeds: list[int] | None = None, device: str = "cpu"):
    """The agent of algorithm `cfg.name` (an `algo` config), shaped by `env` (one member's), for
    `iterations` trainer iterations; `seeds`: one per member (None: one agent from the global RNG).
    An env whose actions are of a kind the algorithm does not take is refused in one line. The loss
    and whatever else reads episode ends read the env's own keys (rlpipe/envs/keys.py)."""
    from rlpipe.envs import env_keys, is_discrete

    spec = algorithm(cfg.name)
    kind = "discrete" if is_discrete(env.full_action_spec_unbatched[env.action_key]) else "continuous"
    if kind not in spec.action_spaces:
        fit = [name for name, s in ALGORITHMS.items() if kind in s.action_spaces]
        raise ConfigError(f"algo={spec.name} needs a {' or '.join(spec.action_spaces)} action space; this env's "
                          f"actions are {kind} (use algo={' or algo='.join(fit)})")
    agent = spec.builder_function()(cfg, env, iterations=iterations, seeds=seeds, device=device)
    agent.keys = env_keys(env)
    agent.keys.point(agent.loss, *agent.episode_end_readers)  # the reward and end flags where the env keeps them
    return agent

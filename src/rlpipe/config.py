"""Config checks that run before any env, network or worker is built.

Each failure is one `ConfigError` line naming the key, its value and what is allowed.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import math
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from rlpipe.algos import ALGORITHMS, algorithm
from rlpipe.errors import ConfigError
from rlpipe.schema import Config, EnvConfig, LoggerConfig, TrainerConfig
from rlpipe.settings import Checked, need, nested_default

# Runs saved by older builds lack the keys added to the schema since; saved_config() fills each with
# its schema default, which for most keys is what the code did before the key existed (algo.n_steps=1,
# a one-step target). Where the default is not, each algorithm's spec keeps the old value
# (`AlgorithmSpec.keys_added_since`), and this table the trainer's, so that an older run loads as it trained.
TRAINER_KEYS_ADDED_SINCE: dict[str, Any] = {"trainer.eval_seeds": "continued"}


# Keys that runs saved by older builds hold and this build no longer has: dropped when they load.
KEYS_REMOVED_SINCE = ("algo.builder",)  # the module function that built the agent: the registry's spec names it now


def saved_config(path) -> DictConfig:
    """A run's saved config.yaml (to resume it, or to load its agent), with the algo and trainer keys
    added to the schema since it was written: their defaults, or KEYS_ADDED_SINCE's values."""
    cfg = OmegaConf.load(path)
    for key in KEYS_REMOVED_SINCE:
        parent, _, leaf = key.rpartition(".")
        node = OmegaConf.select(cfg, parent)
        if node is not None and leaf in node:
            node.pop(leaf)
    name = OmegaConf.select(cfg, "algo.name")
    defaults = OmegaConf.create({"trainer": OmegaConf.to_container(OmegaConf.structured(TrainerConfig))})
    if name in ALGORITHMS:
        defaults.algo = OmegaConf.to_container(OmegaConf.structured(ALGORITHMS[name].config))
        for key, value in ALGORITHMS[name].keys_added_since.items():
            OmegaConf.update(defaults, key, value, merge=False)
    for key, value in TRAINER_KEYS_ADDED_SINCE.items():
        OmegaConf.update(defaults, key, value, merge=False)
    return OmegaConf.merge(defaults, cfg)


def resumed_config(run_dir) -> DictConfig:
    """`resume=<run dir>`'s config: the run's own saved one (src/train.py and rlpipe.train)."""
    if not (Path(run_dir) / "config.yaml").is_file():
        raise ConfigError(f"resume={run_dir} is not a run directory: it has no config.yaml")
    return saved_config(Path(run_dir) / "config.yaml")


def check_device(name: str) -> None:
    import torch

    try:
        device = torch.device(name)
    except (RuntimeError, TypeError):
        raise ConfigError(f"device={name!r} is not a torch device: use cpu, cuda or cuda:<index>") from None
    if device.type == "cuda" and not torch.cuda.is_available():
        raise ConfigError(f"device={name}: this machine has no CUDA device (torch.cuda.is_available() is False; "
                          f"torch {torch.__version__}); use device=cpu")
    if device.type == "cuda" and device.index is not None and device.index >= torch.cuda.device_count():
        raise ConfigError(f"device={name}: this machine has {torch.cuda.device_count()} CUDA device(s)")
    if device.type not in ("cpu", "cuda"):
        raise ConfigError(f"device={name}: only cpu and cuda are supported")


def compile_options(options: dict, backend: str = "inductor") -> dict:
    """`trainer.compile_options` as `torch.compile(options=...)` takes them: nested keys joined by dots
    (`+trainer.compile_options.cpp.simdlen=1` composes as {cpp: {simdlen: 1}}), each an inductor
    config key; an unknown one is refused here, before anything is built, not at the first update."""
    import torch
    import torch._inductor

    def flat(tree: dict, prefix: str = "") -> dict:
        out = {}
        for key, value in tree.items():
            out.update(flat(value, f"{prefix}{key}.") if isinstance(value, dict) else {f"{prefix}{key}": value})
        return out

    options = flat(options)
    if options and backend != "inductor":
        key = next(iter(options))
        raise ConfigError(f"trainer.compile_options.{key} is an inductor option, and trainer.compile_backend="
                          f"{backend} takes none (drop them: ~trainer.compile_options.{key.split('.')[0]})")
    known = set(torch._inductor.list_options())
    unknown = [k for k in options if k not in known]
    if unknown:
        raise ConfigError(f"trainer.compile_options.{unknown[0]} is not a torch.compile (inductor) option "
                          f"of torch {torch.__version__}")
    return options


def _non_finite(tree, prefix: str = ""):
    """The first key holding a NaN or infinite float, or None."""
    for key, value in (tree.items() if isinstance(tree, dict) else enumerate(tree)):
        if isinstance(value, dict | list):
            found = _non_finite(value, f"{prefix}{key}.")
            if found is not None:
                return found
        elif isinstance(value, float) and not math.isfinite(value):
            return f"{prefix}{key}", value
    return None


def unknown_key(node: dict, schema: type, prefix: str = "") -> str | None:
    """The first key of `node` that `schema` (a dataclass) does not declare, recursing into nested
    dataclass fields: Hydra's `+key=value` adds keys even to a typed config, where a typo must fail."""
    fields = {f.name: f for f in dataclasses.fields(schema)}
    for key, value in node.items():
        if key not in fields:
            return f"{prefix}{key}"
        sub = nested_default(fields[key])
        if isinstance(value, dict) and sub is not None:
            found = unknown_key(value, type(sub), f"{prefix}{key}.")
            if found is not None:
                return found
    return None


def instance(schema: type, tree: dict, base: Checked | None = None, **given) -> Checked:
    """A schema instance from a resolved config tree, nested configs too, to check: the keys it lacks
    keep the defaults (`base`'s: PPO's actor is an ActorConfig with PPO's own defaults)."""
    kwargs = dict(given)
    for f in dataclasses.fields(schema):
        if f.name in tree and f.name not in given:
            value = tree[f.name]
            sub = getattr(base, f.name) if base is not None else nested_default(f)
            nest = isinstance(sub, Checked) and isinstance(value, dict)
            kwargs[f.name] = instance(type(sub), value, sub) if nest else value
    return dataclasses.replace(base, **kwargs) if base is not None else schema(**kwargs)


def check_collector(collector: dict) -> None:
    """The collector group has no schema (its keys pass through to TorchRL): its few checks are here."""
    if "ray_address" in collector and importlib.util.find_spec("ray") is None:
        raise ConfigError('collector=ray needs Ray, an optional extra: pip install -e ".[ray]"')
    if "num_workers" in collector:
        workers = int(collector["num_workers"])
        need(workers >= 1, "collector.num_workers", workers, "an integer >= 1")
        if "ray_address" not in collector:  # local worker processes: pipes and shared buffers each
            import resource

            files = resource.getrlimit(resource.RLIMIT_NOFILE)[0]
            most = max(1, files // 32)  # an estimate (not measured): ~32 open files per TorchRL worker process
            need(workers <= most, "collector.num_workers", workers,
                 f"at most {most} here: this process may open {files} files and each worker process holds "
                 f"pipes and shared buffers (ulimit -n raises it)")


def check_config(cfg: DictConfig) -> None:
    """Unknown keys, non-finite values, then each schema's own check (rlpipe/schema.py: the declared
    ranges, then the rules between keys), then what depends on this machine: device, compile options
    and collector workers."""
    tree = OmegaConf.to_container(cfg, resolve=True)
    algo = algorithm(tree.get("algo", {}).get("name")).config
    for key, schema in (("", Config), ("env.", EnvConfig), ("algo.", algo),  # Config's recurses into trainer.*
                        ("logger.", LoggerConfig)):
        typo = unknown_key(tree if not key else tree.get(key[:-1], {}), schema, key)
        if typo is not None:
            raise ConfigError(f"{typo} is not a setting of this config (a misspelled or unused key?)")
    bad = _non_finite(tree)
    if bad is not None:  # no setting here is meant to be NaN or infinite; caught before iteration 1
        raise ConfigError(f"{bad[0]}={bad[1]} is not a finite number")
    root = instance(Config, tree, algo=instance(algo, tree["algo"]), env=instance(EnvConfig, tree["env"]),
                    logger=instance(LoggerConfig, tree.get("logger", {})))
    root.check(root)
    check_device(root.device)
    compile_options(root.trainer.compile_options, root.trainer.compile_backend)
    check_collector(root.collector)
    if root.collector.get("_target_") == "rlpipe.rollout.Rollout":
        from rlpipe import rollout

        rollout.check(tree, algorithm(root.algo.name))

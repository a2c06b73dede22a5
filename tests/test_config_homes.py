"""One home per config key (issue 33): a default lives in its schema dataclass (rlpipe/schema.py) and
nowhere else. A YAML that sets a key to the value the config already has without it is a second,
silent home (it stops following the default), so each one fails here: group files (conf/algo/,
conf/config.yaml) hold no values at all, conf/env/ only what differs from `EnvConfig`, and the
tuned/ and experiment/ files only what differs from what the config composes to without them.
"""

from __future__ import annotations

import dataclasses
import shutil
import tempfile
from pathlib import Path

import pytest
import yaml
from hydra import compose, initialize_config_dir
from omegaconf import DictConfig, OmegaConf

from conftest import CONF
from rlpipe.algos import ALGORITHMS
from rlpipe.config import TRAINER_KEYS_ADDED_SINCE, saved_config
from rlpipe.schema import EnvConfig

ABSENT = object()


def leaves(tree: dict, prefix: str = "") -> dict:
    """The values a YAML body sets, by dotted path (a list or an empty dict is one value)."""
    out = {}
    for key, value in tree.items():
        if isinstance(value, dict) and value:
            out.update(leaves(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def lookup(tree, path: str):
    for key in path.split("."):
        if not isinstance(tree, dict) or key not in tree:
            return ABSENT
        tree = tree[key]
    return tree


def body(path: Path) -> dict:
    return {k: v for k, v in (yaml.safe_load(path.read_text()) or {}).items() if k != "defaults"}


def schema_default(schema: type, path: str):
    return lookup(OmegaConf.to_container(OmegaConf.structured(schema)), path)


def repeats(conf: Path, overrides: list[str], base: dict, settings: dict) -> dict:
    """The `settings` a file makes that `base` (the config composed without the file) already has; where
    the file adds the node (an experiment's `search:`), compared with the node's schema default."""
    found, full = {}, None
    for key, value in settings.items():
        before = lookup(base, key)
        if before is ABSENT:
            if full is None:
                full = compose_typed(conf, overrides)
            parent, _, name = key.rpartition(".")
            node = OmegaConf.select(full, parent)
            schema = OmegaConf.get_type(node) if isinstance(node, DictConfig) else None
            if schema is not None and dataclasses.is_dataclass(schema):
                before = schema_default(schema, name)
        if before == value:
            found[key] = value
    return found


def compose_typed(conf: Path, overrides: list[str]):
    with initialize_config_dir(config_dir=str(conf), version_base="1.3"):
        return compose("config", overrides=overrides)


def second_homes(conf: Path, name: str) -> list[str]:
    """The keys that conf/<name> (a YAML file) sets where its schema, or a file below it, already does."""
    path, group = conf / name, name.split("/")[0]
    settings = leaves(body(path))
    if group == "algo":  # the algorithm's schema holds every default: anything set here is a second home
        return [f"{name}: {k}={v!r} (schema: {schema_default(ALGORITHMS[path.stem].config, k)!r})"
                for k, v in settings.items()]
    if name == "config.yaml":  # Config and TrainerConfig hold them
        return [f"{name}: {k}={v!r}" for k, v in settings.items() if not k.startswith("hydra.")]
    if group == "env":
        return [f"{name}: {k}={v!r} is EnvConfig's default" for k, v in settings.items()
                if schema_default(EnvConfig, k) == v]
    if group == "tuned":  # compared with the pair without its tuned file
        algo, env = path.stem.split("_", 1)
        overrides = [f"algo={algo}", f"env={env}"]
        base = OmegaConf.to_container(compose_typed(conf, [*overrides, "~tuned"]))  # unresolved: ${..} stays
    else:  # an experiment, compared with its defaults list alone (in a copy of conf/: others read it)
        overrides = [f"experiment={path.stem}"]
        with tempfile.TemporaryDirectory() as tmp:
            shutil.copytree(conf, Path(tmp) / "conf")
            kept = {k: v for k, v in (yaml.safe_load(path.read_text()) or {}).items() if k == "defaults"}
            (Path(tmp) / "conf" / name).write_text("# @package _global_\n" + yaml.safe_dump(kept))
            base = OmegaConf.to_container(compose_typed(Path(tmp) / "conf", overrides))
    return [f"{name}: {k}={v!r} repeats what it composes to without it"
            for k, v in repeats(conf, overrides, base, settings).items()]


YAMLS = sorted(str(p.relative_to(CONF)) for group in ("algo", "env", "tuned", "experiment")
               for p in (CONF / group).glob("*.yaml"))


def unanimous_env_values(conf: Path) -> list[str]:
    """An `EnvConfig` default that every env file replaces with the same value is not the default."""
    files = [body(p) for p in sorted((conf / "env").glob("*.yaml"))]
    found = []
    for f in dataclasses.fields(EnvConfig):
        values, default = [lookup(b, f.name) for b in files], schema_default(EnvConfig, f.name)
        if ABSENT not in values and all(v == values[0] for v in values) and values[0] != default:
            found.append(f"env.{f.name}: every conf/env file sets {values[0]!r}; EnvConfig says {default!r}")
    return found


@pytest.mark.parametrize("name", ["config.yaml", *YAMLS])
def test_every_default_has_one_home(name):
    assert second_homes(CONF, name) == []


def test_no_env_default_is_replaced_by_every_env(tmp_path):
    assert unanimous_env_values(CONF) == []
    shutil.copytree(CONF, tmp_path / "conf")
    for path in (tmp_path / "conf" / "env").glob("*.yaml"):  # what the schema's default should then be
        path.write_text(path.read_text() + "num_envs: 8\n")
    assert unanimous_env_values(tmp_path / "conf") == ["env.num_envs: every conf/env file sets 8; EnvConfig says 4"]


@pytest.mark.parametrize("file, text, flagged", [
    ("algo/dqn.yaml", "double_dqn: true\n", "algo/dqn.yaml: double_dqn=True"),
    ("algo/ppo.yaml", "actor:\n  lr: 1.0e-3\n", "algo/ppo.yaml: actor.lr=0.001"),  # a second value, too
    ("config.yaml", "seed: 0\n", "config.yaml: seed=0"),
    ("env/cartpole.yaml", "num_envs: 4\n", "env/cartpole.yaml: num_envs=4"),
    ("tuned/dqn_acrobot.yaml", "env:\n  num_envs: 4\n", "tuned/dqn_acrobot.yaml: env.num_envs=4"),
    ("experiment/mountaincar_rainbow.yaml", "trainer:\n  iterations: 29750\n",  # mountaincar_dqn_120k's
     "experiment/mountaincar_rainbow.yaml: trainer.iterations=29750"),
    ("experiment/mountaincar_dqn_optuna.yaml", "  n_trials: 20\n",  # SearchConfig's default, in its search:
     "experiment/mountaincar_dqn_optuna.yaml: search.n_trials=20"),
])
def test_a_default_set_twice_is_flagged(tmp_path, file, text, flagged):
    conf = tmp_path / "conf"
    shutil.copytree(CONF, conf)
    (conf / file).write_text((conf / file).read_text() + text)
    found = second_homes(conf, file)
    assert len(found) == 1 and found[0].startswith(flagged), found


def test_keys_an_older_run_lacks_load_as_that_build_ran(tmp_path):
    """saved_config() fills keys added to the schema since a run was saved; where today's default is
    not what the code did before the key existed, the algorithm's spec gives the old value."""
    for algo, old in ((name, spec.keys_added_since) for name, spec in ALGORITHMS.items() if spec.keys_added_since):
        cfg = OmegaConf.to_container(OmegaConf.load(CONF.parent / "tests/fixtures/pre_split/a2c/config.yaml"))
        cfg["algo"] = {"name": algo, "builder": f"rlpipe.algos.{algo}.make_agent"}  # saved before every other key
        (tmp_path / "config.yaml").write_text(OmegaConf.to_yaml(cfg))
        loaded = saved_config(tmp_path / "config.yaml")
        for key, value in old.items():
            assert OmegaConf.select(loaded, key) == value, (algo, key)
        current = OmegaConf.structured(ALGORITHMS[algo].config)
        for key in leaves(OmegaConf.to_container(current)):  # every other key: today's default
            if f"algo.{key}" not in old:
                assert OmegaConf.select(loaded.algo, key) == OmegaConf.select(current, key), (algo, key)
        assert "builder" not in loaded.algo  # KEYS_REMOVED_SINCE: the registry chooses the builder now
        for key, value in TRAINER_KEYS_ADDED_SINCE.items():
            assert OmegaConf.select(loaded, key) == value, (algo, key)


def test_every_algorithm_is_one_package_with_its_builder_and_its_config_class():
    """The registry (rlpipe.algos.ALGORITHMS) and conf/algo/ name the same algorithms; each spec's
    config class and builder live in the algorithm's own package, at their old import paths too."""
    import importlib

    assert ALGORITHMS.keys() == {p.stem for p in (CONF / "algo").glob("*.yaml")}
    for name, spec in ALGORITHMS.items():
        package = importlib.import_module(f"rlpipe.algos.{name}")
        assert spec.config.__module__ == f"rlpipe.algos.{name}.config" and spec.config().name == name
        assert spec.builder_function().__module__ == f"rlpipe.algos.{name}.agent"
        assert package.make_agent is spec.builder_function() and package.SPEC is spec

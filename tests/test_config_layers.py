"""How the config layers compose: every tuned pair (`algo=<a> env=<e>`) and every experiment.

- The composed configs match the snapshot in tests/fixtures/composed/ (a move of the code or of a
  key's home leaves every recipe as it was; `RLPIPE_UPDATE_SNAPSHOTS=1 pytest tests/test_config_layers.py`
  rewrites it after an intended change, which its diff then shows).
- A key that two layers (env file, tuned file, experiment file) set to different values is an
  override; each one is intended, and says why in a comment on its line in the later layer.
"""

from __future__ import annotations

import json
import os
import re

import pytest
import yaml
from omegaconf import OmegaConf

from conftest import CONF, compose_config

SNAPSHOTS = CONF.parent / "tests" / "fixtures" / "composed"
TUNED = sorted(p.stem for p in (CONF / "tuned").glob("*.yaml"))
EXPERIMENTS = sorted(p.stem for p in (CONF / "experiment").glob("*.yaml"))
CASES = [f"tuned/{name}" for name in TUNED] + [f"experiment/{name}" for name in EXPERIMENTS]


def pair(tuned: str) -> tuple[str, str]:
    """tuned/<algo>_<env>.yaml's algo and env (an env name may hold underscores, an algo's never)."""
    algo, env = tuned.split("_", 1)
    return algo, env


def overrides(case: str) -> list[str]:
    group, name = case.split("/")
    if group == "tuned":
        algo, env = pair(name)
        return [f"algo={algo}", f"env={env}"]
    return [f"experiment={name}"]


def composed(case: str) -> dict:
    return OmegaConf.to_container(compose_config(overrides(case)), resolve=True)


@pytest.mark.parametrize("case", CASES)
def test_every_recipe_composes_as_its_snapshot(case):
    path = SNAPSHOTS / f"{case.replace('/', '__')}.json"
    config = composed(case)
    if os.environ.get("RLPIPE_UPDATE_SNAPSHOTS") == "1":
        path.write_text(json.dumps(config, indent=1, sort_keys=True) + "\n")
    assert path.is_file(), f"no snapshot of {case}: RLPIPE_UPDATE_SNAPSHOTS=1 pytest {__file__}"
    assert config == json.loads(path.read_text())


def test_every_recipe_has_a_snapshot_and_every_snapshot_a_recipe():
    assert sorted(p.stem.replace("__", "/") for p in SNAPSHOTS.glob("*.json")) == sorted(CASES)


def leaves(tree: dict, prefix: str = "") -> dict:
    out = {}
    for key, value in tree.items():
        if isinstance(value, dict) and value and "_target_" not in value:
            out.update(leaves(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def settings(path) -> dict:
    """What a YAML file sets, by its global dotted path (conf/env/ and conf/algo/ files are packaged
    under their group; tuned/ and experiment/ files are global)."""
    body = {k: v for k, v in (yaml.safe_load(path.read_text()) or {}).items() if k != "defaults"}
    group = path.parent.name
    return leaves({group: body} if group in ("env", "algo") else body)


def commented(path, key: str) -> bool:
    """Whether the line that sets `key`'s leaf in `path` carries a comment (its reason), or follows one."""
    leaf, lines = key.rsplit(".", 1)[-1], path.read_text().splitlines()
    return any(re.match(rf"\s*{re.escape(leaf)}:", line) and ("#" in line or lines[i - 1].lstrip().startswith("#"))
               for i, line in enumerate(lines))


def layers(case: str) -> list:
    """The files a recipe composes from, first to last."""
    group, name = case.split("/")
    if group == "tuned":
        algo, env = pair(name)
        return [CONF / "algo" / f"{algo}.yaml", CONF / "env" / f"{env}.yaml", CONF / "tuned" / f"{name}.yaml"]
    path = CONF / "experiment" / f"{name}.yaml"
    picked = {}
    for entry in yaml.safe_load(path.read_text()).get("defaults", []):
        if isinstance(entry, dict):
            for key, value in entry.items():
                picked[key.replace("override /", "")] = value
    cfg = compose_config(overrides(case))
    algo, env = picked.get("algo", cfg.algo.name), picked.get("env")
    files = [CONF / "algo" / f"{algo}.yaml"]
    if env is not None:
        files.append(CONF / "env" / f"{env}.yaml")
        if (CONF / "tuned" / f"{algo}_{env}.yaml").is_file():
            files.append(CONF / "tuned" / f"{algo}_{env}.yaml")
    return [*files, path]


def overrides_without_reason(case: str) -> list[str]:
    found, seen = [], {}
    for path in layers(case):
        for key, value in settings(path).items():
            if key in seen and seen[key][1] != value and not commented(path, key):
                found.append(f"{path.relative_to(CONF)}: {key}={value!r} overrides "
                             f"{seen[key][0].relative_to(CONF)}'s {seen[key][1]!r} with no reason on its line")
            seen[key] = (path, value)
    return found


@pytest.mark.parametrize("case", CASES)
def test_every_override_between_layers_says_why(case):
    assert overrides_without_reason(case) == []

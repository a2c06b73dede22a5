"""A user's Gymnasium env, registered by id in the user's module (docs/guide/custom-envs.md's
example, as the page shows it), trains with `env.name=module:EnvId-v0`."""

from __future__ import annotations

import re

import pytest

from conftest import ROOT, compose_config
from rlpipe.errors import ConfigError


@pytest.fixture
def corridor_module(tmp_path, monkeypatch):
    page = (ROOT / "docs" / "guide" / "custom-envs.md").read_text()
    (tmp_path / "my_corridor.py").write_text(re.findall(r"```python\n(.*?)```", page, re.S)[0])
    monkeypatch.syspath_prepend(str(tmp_path))
    return "my_corridor:Corridor-v0"


def test_a_registered_gymnasium_env_trains_by_its_module_and_id(tmp_path, corridor_module):
    from rlpipe.trainer import train

    cfg = compose_config(["algo=dqn", "env=cartpole", "env.backend=gymnasium", f"env.name={corridor_module}",
                          "env.max_episode_steps=50", "env.success=-10", "trainer.iterations=40",
                          "trainer.eval_every=20", "trainer.log_every=20", "trainer.eval_episodes=2",
                          "trainer.final_eval_episodes=2", "trainer.validation_episodes=2", "trainer.compile=false",
                          "trainer.progress_bar=false", "algo.init_random_frames=32"])
    train(cfg, tmp_path / "run")
    rows = (tmp_path / "run" / "metrics.csv").read_text().splitlines()
    header = rows[0].split(",")
    returns = [float(r.split(",")[header.index("eval_return_mean")]) for r in rows[1:]]
    assert len(returns) == 3 and all(-50.0 <= r <= -5.0 for r in returns)  # the goal is 5 steps away
    assert (tmp_path / "run" / "summary.json").is_file()


@pytest.mark.parametrize("name, says", [
    ("no_such_module_here:Corridor-v0", "its module 'no_such_module_here' does not import"),
    ("json:NoSuchCorridor-v0", "is not a Gymnasium env here"),  # the module imports, registers no such id
])
def test_a_module_that_does_not_import_or_register_is_one_line(name, says):
    with pytest.raises(ConfigError, match=says):
        from rlpipe.config import check_config

        check_config(compose_config(["algo=dqn", "env=cartpole", "env.backend=gymnasium", f"env.name={name}"]))

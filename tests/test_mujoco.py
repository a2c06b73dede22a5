"""MuJoCo's locomotion envs (Gymnasium v5): configs, episode ends, exact state snapshots, one-line
errors."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
import torch
from tensordict import TensorDict

from conftest import ROOT, compose_config, run_train
from rlpipe.envs import family_of, make_env

ENVS = {"halfcheetah": ("HalfCheetah-v5", 17, 6), "hopper": ("Hopper-v5", 11, 3), "walker2d": ("Walker2d-v5", 17, 6),
        "ant": ("Ant-v5", 105, 8), "humanoid": ("Humanoid-v5", 348, 17)}


@pytest.mark.parametrize("name", list(ENVS))
def test_each_mujoco_config_builds_its_v5_env_in_float32(name):
    gym_id, observations, actions = ENVS[name]
    cfg = compose_config(["algo=sac", f"env={name}"])
    assert cfg.env.name == gym_id and cfg.env.max_episode_steps == 1000
    env = make_env(cfg.env, train=True, seed=0, num_envs=2)
    td = env.rollout(3, break_when_any_done=False)
    assert td["next", "observation"].shape == (2, 3, observations) and td["next", "observation"].dtype == torch.float32
    assert td["action"].shape == (2, 3, actions)


def _random_steps(env, td, steps, seed):
    """`steps` steps of fixed random actions in the action box; the per-step tensordicts."""
    g = torch.Generator().manual_seed(seed)
    spec = env.action_spec
    out = []
    for _ in range(steps):
        td["action"] = spec.space.low + (spec.space.high - spec.space.low) * torch.rand(spec.shape, generator=g)
        result, td = env.step_and_maybe_reset(td)
        out.append(result["next"].clone())
    return torch.stack(out, 1), td


def test_halfcheetah_only_truncates_and_hopper_terminates():
    cheetah = make_env(compose_config(["algo=sac", "env=halfcheetah", "env.max_episode_steps=20"]).env, train=True,
                       seed=0, num_envs=2)
    steps, _ = _random_steps(cheetah, cheetah.reset(), 20, seed=1)
    assert not steps["terminated"].any() and steps["truncated"][:, -1].all() and not steps["truncated"][:, :-1].any()
    hopper = make_env(compose_config(["algo=sac", "env=hopper"]).env, train=True, seed=0, num_envs=2)
    steps, _ = _random_steps(hopper, hopper.reset(), 200, seed=1)  # random torques topple it in tens of steps
    assert steps["terminated"].any(dim=1).all() and not steps["truncated"].any()


def test_a_time_limit_end_bootstraps_and_a_termination_does_not():
    from rlpipe.algos import make_agent

    cfg = compose_config(["algo=td3", "env=hopper", "algo.actor.num_cells=[8]", "algo.critic.num_cells=[8]"])
    env = make_env(cfg.env, train=True, seed=0)
    agent = make_agent(cfg.algo, env, iterations=1)
    n = 4
    ends = torch.tensor([[False], [True], [False], [False]])  # rows 1: terminated; 2: truncated (time limit)
    truncated = torch.tensor([[False], [False], [True], [False]])
    g = torch.Generator().manual_seed(0)
    batch = TensorDict({"observation": torch.randn(n, 11, generator=g), "action": torch.rand(n, 3, generator=g) - 0.5,
                        "next": {"observation": torch.randn(n, 11, generator=g), "reward": torch.ones(n, 1),
                                 "terminated": ends, "truncated": truncated, "done": ends | truncated}}, [n])
    _, metadata = agent.loss.value_loss(batch)
    bootstrapped = 1.0 + cfg.algo.gamma * metadata["next_state_value"]
    torch.testing.assert_close(metadata["target_value"][[0, 2, 3]], bootstrapped[[0, 2, 3]])
    assert metadata["target_value"][1] == 1.0 and metadata["next_state_value"][1] != 0


@pytest.mark.parametrize("name", ["hopper", "halfcheetah"])
def test_a_restored_snapshot_continues_each_copy_exactly(name):
    """Each copy's MuJoCo integration state, RNG and counters: a fresh env restored from a snapshot
    taken mid-episode steps on bitwise as the original does (Hopper's terminations and resets included)."""
    cfg = compose_config(["algo=sac", f"env={name}", "env.max_episode_steps=60"])
    original = make_env(cfg.env, train=True, seed=[0, 1], num_envs=2)
    _, td = _random_steps(original, original.reset(), 37, seed=2)
    family = family_of(cfg.env)
    assert family.name == "mujoco"
    saved, carried = family.snapshot(original), td.clone()
    assert saved is not None and len(saved) == 4
    expected, _ = _random_steps(original, td, 80, seed=3)
    fresh = make_env(cfg.env, train=True, seed=[7, 8], num_envs=2)
    fresh.reset()
    family.restore(fresh, saved)
    got, _ = _random_steps(fresh, carried, 80, seed=3)
    assert expected["terminated"].any() or name == "halfcheetah"
    for key in ("observation", "reward", "terminated", "truncated"):
        assert torch.equal(got[key], expected[key]), key


def test_an_unknown_env_id_is_one_line(tmp_path):
    proc = run_train(["algo=sac", "env=halfcheetah", "env.name=HalfCheeta-v5", f"hydra.run.dir={tmp_path}/run"],
                     cwd=tmp_path)
    assert proc.returncode != 0
    lines = proc.stderr.strip().splitlines()
    assert lines == ["config error: env.name='HalfCheeta-v5' is not a Gymnasium env here: Environment `HalfCheeta` "
                     "doesn't exist. Did you mean: `HalfCheetah`?"]


def test_mujoco_missing_is_one_line_naming_the_install(tmp_path):
    """With `import mujoco` failing (as without the package), the config check names the pip install."""
    script = ("import sys; sys.modules['mujoco'] = None\n"  # None in sys.modules: import raises ImportError
              f"sys.argv = ['train.py', 'algo=sac', 'env=halfcheetah', 'hydra.run.dir={tmp_path}/run']\n"
              f"sys.path.insert(0, {str(ROOT / 'src')!r})\n"
              f"import runpy; runpy.run_path({str(ROOT / 'src' / 'train.py')!r}, run_name='__main__')\n")
    proc = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode != 0
    assert proc.stderr.strip().splitlines()[-1] == (
        "config error: env.name='HalfCheetah-v5' needs a simulator that is not installed: "
        'MuJoCo is not installed, run `pip install "gymnasium[mujoco]"`')


def test_a_mujoco_episode_films_headless(tmp_path):
    """No display here: rlpipe/video.py picks MuJoCo's EGL backend (Gymnasium would try GLFW first)."""
    from rlpipe.video import record_episodes

    cfg = compose_config(["algo=td3", "env=halfcheetah", "env.max_episode_steps=10"])
    video = record_episodes(cfg.env, None, tmp_path / "cheetah", episodes=1, seed=0)
    assert video["frames"] == 11 and (tmp_path / "cheetah.mp4").stat().st_size > 0


def test_a_missing_opengl_library_for_mujoco_videos_is_one_line(tmp_path):
    """MUJOCO_GL=osmesa without libOSMesa (not installed here) stands for any missing GL library.
    In a subprocess: the backend's import sets PyOpenGL's platform for the whole process."""
    script = ("import sys; from pathlib import Path; sys.path.insert(0, 'tests')\n"
              "from conftest import compose_config\n"
              "from rlpipe.errors import ConfigError\n"
              "from rlpipe.video import record_episodes\n"
              "cfg = compose_config(['algo=td3', 'env=halfcheetah', 'env.max_episode_steps=10'])\n"
              "try:\n"
              f"    record_episodes(cfg.env, None, Path({str(tmp_path)!r}) / 'v', episodes=1, seed=0)\n"
              "except ConfigError as e:\n"
              "    print(e)\n")
    proc = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=300,
                          env={**os.environ, "MUJOCO_GL": "osmesa"})
    lines = proc.stdout.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("HalfCheetah-v5 cannot render here: MuJoCo's MUJOCO_GL=osmesa"), \
        proc.stdout + proc.stderr
    assert lines[0].endswith("apt-get install libosmesa6)") and not (tmp_path / "v.mp4").exists()


def test_loading_the_v5_models_prints_no_deprecation_noise():
    """MuJoCo 4's `settotalmass` warning (printed by its C library on every model load) goes to debug
    logging: a 4-copy env and an evaluation env leave the console clean."""
    script = ("import sys; sys.path.insert(0, 'tests')\n"
              "from conftest import compose_config\n"
              "from rlpipe.envs import make_env\n"
              "cfg = compose_config(['algo=sac', 'env=humanoid'])\n"
              "make_env(cfg.env, train=True, seed=0).rollout(2)\n"
              "make_env(cfg.env, train=False, seed=1, num_envs=2).rollout(2)\n"
              "print('built')\n")
    proc = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0 and proc.stdout.strip() == "built", proc.stderr[-2000:]
    assert "settotalmass" not in proc.stderr + proc.stdout


def test_a_replay_too_big_for_memory_is_one_line_before_it_is_allocated(monkeypatch):
    """SAC on Humanoid keeps 1M transitions per member by default: with 3 members that is more than
    a machine of 1 GiB has, refused before the storage exists (it would fail only once filled)."""
    from rlpipe import replay
    from rlpipe.algos import make_agent
    from rlpipe.errors import ConfigError

    monkeypatch.setattr(replay, "available_memory", lambda: 2**30)
    cfg = compose_config(["algo=sac", "env=humanoid", "num_seeds=3", "algo.buffer_size=1000000"])
    env = make_env(cfg.env, train=True, seed=0)
    # 348 float32 observations twice, 17 float32 torques, the reward, 3 end flags, n-step's int64 count
    with pytest.raises(ConfigError, match=r"^algo.buffer_size=1000000 with 3 member\(s\) needs 8.0 GiB of replay "
                                          r"\(2867 bytes a transition\) and this machine has 1.0 GiB available"):
        make_agent(cfg.algo, env, iterations=1, seeds=[0, 1, 2])
    env.close()

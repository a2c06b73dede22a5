"""The torch-native classic-control envs (env.backend=torch) step exactly as Gymnasium's."""

from __future__ import annotations

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest
import torch

from conftest import SMALL, compose_config
from rlpipe.envs import make_env
from rlpipe.errors import ConfigError
from rlpipe.run_outputs import read_metrics
from rlpipe.torch_envs import TORCH_ENVS


@pytest.mark.parametrize("seed", [123, 12345])
@pytest.mark.parametrize("name", sorted(TORCH_ENVS))
def test_same_seeds_and_actions_give_gymnasiums_steps_and_resets(name, seed):
    """1,500 random steps of 8 copies seeded `seed + i`, resets included: identical observations,
    rewards, terminated, truncated and float64 states; three of Acrobot's 500-step episodes per copy.
    Acrobot's squares once ran as x * x, not Gymnasium's pow (torch_envs._square): here its float64
    states parted by an ulp at step 67 (seed 123) and 53 (12345), its float32 observations only at
    steps 449 and 329, late in an episode. The states catch a difference before Acrobot's chaos grows it."""
    copies, steps = 8, 1500
    max_steps = gym.spec(name).max_episode_steps
    reference = [gym.make(name) for _ in range(copies)]
    expected_obs = np.stack([e.reset(seed=seed + i)[0] for i, e in enumerate(reference)])
    env = TORCH_ENVS[name](num_envs=copies, max_episode_steps=max_steps)
    td = env.reset(seed=seed)
    assert torch.equal(td["observation"], torch.from_numpy(expected_obs))
    rng = np.random.default_rng(seed)
    episodes = terminations = 0
    for t in range(steps):
        if env.num_actions is not None:
            actions = rng.integers(env.num_actions, size=copies)
            gym_actions = [int(a) for a in actions]
        else:  # continuous, a little beyond the bounds too (both clip)
            actions = rng.uniform(-1.2 * env.max_action, 1.2 * env.max_action, size=(copies, 1)).astype(np.float32)
            gym_actions = list(actions)
        td["action"] = torch.from_numpy(actions)
        td, td_next = env.step_and_maybe_reset(td)
        results = [e.step(a) for e, a in zip(reference, gym_actions, strict=True)]
        obs = np.stack([r[0] for r in results])
        assert torch.equal(td["next", "observation"], torch.from_numpy(obs)), f"step {t}"
        # TorchRL keeps rewards in float32, as it does a Gymnasium env's float64 ones
        assert td["next", "reward"].squeeze(-1).tolist() == [float(np.float32(r[1])) for r in results]
        assert td["next", "terminated"].squeeze(-1).tolist() == [r[2] for r in results]
        assert td["next", "truncated"].squeeze(-1).tolist() == [r[3] for r in results]
        for i, (e, r) in enumerate(zip(reference, results, strict=True)):
            if r[2] or r[3]:
                episodes += 1
                terminations += r[2]
                obs[i] = e.reset()[0]  # the copy's next episode, from its own generator
        assert torch.equal(td_next["observation"], torch.from_numpy(obs))
        states = np.stack([np.asarray(e.unwrapped.state, dtype=np.float64) for e in reference])
        assert torch.equal(env.state, torch.from_numpy(states)), f"step {t}"  # Acrobot resets to float32 values
        td = td_next
    # Random actions never bring MountainCar's car up nor Acrobot's tip over the bar; a pendulum never ends.
    assert episodes > 19 and (terminations > 0 or name != "CartPole-v1")


def _squares_and_scalars():
    x = np.random.default_rng(0).uniform(-40.0, 40.0, (3, 20_000))
    return x, np.array([[np.float64(v) ** 2 for v in row] for row in x])


def test_acrobots_squares_round_as_gymnasiums_on_this_machine():
    """Gymnasium squares NumPy float64 scalars (`dtheta1**2`): libm's pow, which x * x is not in a few
    arguments of 10,000. `_square` takes np.power with an array exponent where this machine's NumPy
    runs it as libm's pow per element (`_power_is_libm` checks, once), else Python's pow (NumPy's
    SIMD power, as on AVX-512 CPUs): the path this machine takes gives the scalar's result."""
    from rlpipe import torch_envs

    x, scalar = _squares_and_scalars()
    assert not np.array_equal(x * x, scalar)
    assert np.array_equal(torch_envs._square(np, x), scalar)
    if torch_envs._power_is_libm():  # the detection's claim, on far more arguments than its probe
        assert np.array_equal(np.power(x, np.full_like(x, 2.0)), scalar)
    assert torch.equal(torch_envs._square(torch, torch.from_numpy(x)), torch.from_numpy(x * x))


def test_the_python_pow_path_rounds_as_gymnasium(monkeypatch):
    """The path of machines whose NumPy power is not libm's (AVX-512): Python's pow per element is
    libm's on every machine, so this holds wherever it runs."""
    from rlpipe import torch_envs

    monkeypatch.setattr(torch_envs, "_power_is_libm", lambda: False)
    x, scalar = _squares_and_scalars()
    assert np.array_equal(torch_envs._square(np, x), scalar)


@pytest.mark.parametrize("name", sorted(TORCH_ENVS))
def test_the_torch_ops_path_steps_as_the_numpy_path(name):
    """Off the CPU the same `dynamics` runs in torch: run here on CPU tensors, it must follow the
    NumPy path (Gymnasium's) to float64 rounding, resets included, for 2,000 steps of 4 copies."""
    envs = [TORCH_ENVS[name](num_envs=4) for _ in range(2)]
    envs[1].xp = torch  # what a CUDA env runs
    tds = [env.reset(seed=7) for env in envs]
    rng = np.random.default_rng(1)
    for _ in range(2000):
        if envs[0].num_actions is not None:
            action = torch.from_numpy(rng.integers(envs[0].num_actions, size=4))
        else:
            action = torch.from_numpy(rng.uniform(-2.4, 2.4, size=(4, 1)).astype(np.float32))
        steps = [env.step_and_maybe_reset(td.set("action", action.clone())) for env, td in zip(envs, tds, strict=True)]
        (out_np, next_np), (out_torch, next_torch) = steps
        for key in ("observation", "reward"):
            torch.testing.assert_close(out_torch["next", key], out_np["next", key], rtol=0, atol=1e-5)
        for key in ("terminated", "truncated"):
            assert torch.equal(out_torch["next", key], out_np["next", key])
        torch.testing.assert_close(envs[1].state, envs[0].state, rtol=0, atol=1e-9)
        tds = [next_np, next_torch]


@pytest.mark.parametrize("duplicate", [lambda env: pickle.loads(pickle.dumps(env)), copy.deepcopy],
                         ids=["pickle", "deepcopy"])
def test_a_torch_env_copies_and_steps_on_as_the_original(duplicate):
    """Worker processes and Ray get envs by pickling; a copy must carry the state and generators."""
    env = TORCH_ENVS["CartPole-v1"](num_envs=3)
    td = env.reset(seed=5)
    clone = duplicate(env)
    action, ended = torch.tensor([0, 1, 1]), False
    for _ in range(40):  # past episode ends: the copies' resets draw from their own generators
        out, td = env.step_and_maybe_reset(td.set("action", action))
        out_clone, _ = clone.step_and_maybe_reset(out.exclude("next").clone())
        assert torch.equal(out_clone["next", "observation"], out["next", "observation"])
        ended |= bool(out["next", "done"].any())
    assert ended


def test_env_variants_are_plain_keys():
    heavy = TORCH_ENVS["MountainCar-v0"](num_envs=2, gravity=0.005)
    heavy.reset(seed=0)
    plain = TORCH_ENVS["MountainCar-v0"](num_envs=2)
    plain.reset(seed=0)
    push = torch.tensor([2, 2])
    a = heavy.step(heavy.reset(seed=0).set("action", push))["next", "observation"]
    b = plain.step(plain.reset(seed=0).set("action", push))["next", "observation"]
    assert not torch.equal(a, b)


@pytest.mark.parametrize("overrides", [[], ["algo=a2c", "env=cartpole"]])
def test_a_run_on_the_torch_backend_equals_the_gymnasium_run(tmp_path, overrides):
    """Same seeds, same dynamics: the torch backend trains the same agent, to the last digit."""
    from rlpipe.trainer import train

    small = [o for o in SMALL if not o.startswith("algo.")] if overrides else SMALL
    base = [*small, *overrides, "trainer.iterations=150", "trainer.eval_every=50", "trainer.log_every=25"]
    drop = ("wall_time_s", "iterations_per_s")
    rows = {}
    for backend in ("gymnasium", "torch"):
        train(compose_config([*base, f"env.backend={backend}"]), tmp_path / backend)
        rows[backend] = [{k: v for k, v in r.items() if k not in drop} for r in read_metrics(tmp_path / backend /
                                                                                             "metrics.csv")]
    assert rows["gymnasium"] == rows["torch"] and len(rows["torch"]) > 4


def test_a_torch_backend_without_a_port_is_one_line():
    cfg = compose_config(["algo=a2c", "env=lunarlander_continuous", "env.backend=torch"])
    with pytest.raises(ConfigError, match="LunarLander-v3 has no torch port"):
        make_env(cfg.env, train=True, seed=0)

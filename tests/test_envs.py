"""Reward shaping and the training-only env transforms (on Gymnasium's envs: one copy is an unbatched
env there; the torch backend's training runs equal the Gymnasium backend's, tests/test_torch_envs.py)."""

from __future__ import annotations

import pytest
import torch
from torchrl.modules import RandomPolicy

from conftest import compose_config
from rlpipe.envs import make_env

GYM = "env.backend=gymnasium"


def _rollout(env, steps):
    return env.rollout(steps, RandomPolicy(env.full_action_spec), break_when_any_done=False)


def test_shaping_formula_on_train_env_only():
    cfg = compose_config(["env=mountaincar", "env.num_envs=1", "env.normalize_observations=false", GYM])
    train, plain = make_env(cfg.env, train=True, seed=3), make_env(cfg.env, train=False, seed=3)
    torch.manual_seed(0)
    shaped = _rollout(train, 250)
    torch.manual_seed(0)
    unshaped = _rollout(plain, 250)
    # Same seed, same actions: the same trajectory, only the reward differs.
    torch.testing.assert_close(shaped["next", "observation"], unshaped["next", "observation"])
    assert (unshaped["next", "reward"] == -1).all()
    pos, vel = shaped["next", "observation"][:, :1], shaped["next", "observation"][:, 1:]
    expected = -1 + 0.1 * (pos + 1.2) + 0.1 * vel.abs()
    torch.testing.assert_close(shaped["next", "reward"], expected)
    assert (shaped["next", "reward"] > -1).all()


@pytest.mark.parametrize("normalized", [False, True])
def test_potential_based_shaping_adds_gamma_phi_next_minus_phi_and_nothing_at_a_terminal_state(normalized):
    """F = gamma * Phi(s') - Phi(s), Phi(terminal) = 0, both from the raw observations (also when the
    policy sees normalised ones): over a whole episode the shaping sums to -Phi(s0) plus, for a
    time-limit end, gamma^T Phi(s_T), whatever the policy does."""
    from tensordict import TensorDict

    from rlpipe.envs import MountainCarShaping

    cfg = compose_config(["env=mountaincar", "env.num_envs=1", f"env.normalize_observations={normalized}", GYM,
                          "env.reward_shaping.form=potential", "algo.gamma=0.9"])
    assert cfg.env.reward_shaping.gamma == 0.9  # the algorithm's discount
    raw_cfg = compose_config(["env=mountaincar", "env.num_envs=1", "env.normalize_observations=false", GYM])
    train, plain = make_env(cfg.env, train=True, seed=3), make_env(raw_cfg.env, train=False, seed=3)
    torch.manual_seed(0)
    shaped = _rollout(train, 250)  # a time-limit end at step 200, then a new episode
    torch.manual_seed(0)
    unshaped = _rollout(plain, 250)
    phi = lambda obs: 0.1 * (obs[:, :1] + 1.2) + 0.1 * obs[:, 1:].abs()  # noqa: E731
    expected = -1 + 0.9 * phi(unshaped["next", "observation"]) - phi(unshaped["observation"])
    torch.testing.assert_close(shaped["next", "reward"], expected)
    torch.testing.assert_close(unshaped["next", "reward"], torch.full_like(expected, -1.0))
    # A terminal step (the flag reached) gets -Phi(s) only.
    shaping = MountainCarShaping(form="potential", gamma=0.9)
    obs, goal = torch.tensor([[0.4, 0.02]]), torch.tensor([[0.52, 0.03]])
    step = TensorDict({"observation": goal, "reward": torch.full((1, 1), -1.0),
                       "terminated": torch.ones(1, 1, dtype=torch.bool)}, [1])
    out = shaping._step(TensorDict({"observation": obs, shaping.POTENTIAL: phi(obs)}, [1]), step)
    torch.testing.assert_close(out["reward"], -1 - phi(obs))


def test_shaping_form_is_bonus_or_potential():
    import pytest

    from rlpipe.envs import MountainCarShaping
    from rlpipe.errors import ConfigError

    with pytest.raises(ConfigError, match="bonus or potential"):
        MountainCarShaping(form="potental")


def test_shaping_coefficients_from_config_and_switch_off():
    cfg = compose_config(["env.num_envs=1", "env.normalize_observations=false", "env.reward_shaping.position_coef=0.5",
                          "env.reward_shaping.velocity_coef=0", GYM])
    td = _rollout(make_env(cfg.env, train=True, seed=0), 20)
    torch.testing.assert_close(td["next", "reward"], -1 + 0.5 * (td["next", "observation"][:, :1] + 1.2))
    cfg = compose_config(["env.num_envs=1", "env.reward_shaping=null", GYM])
    assert (_rollout(make_env(cfg.env, train=True, seed=0), 20)["next", "reward"] == -1).all()


def test_truncation_counts_as_terminal_only_where_configured():
    for flag in (True, False):
        cfg = compose_config(["env.num_envs=1", f"env.truncation_is_terminal={flag}", GYM])
        td = _rollout(make_env(cfg.env, train=True, seed=0), 200)  # a random car never reaches the flag
        assert td["next", "truncated"][-1].item() and not td["next", "truncated"][:-1].any()
        assert td["next", "terminated"][-1].item() is flag
        eval_td = _rollout(make_env(cfg.env, train=False, seed=0), 200)
        assert not eval_td["next", "terminated"].any()  # the eval env keeps gym's signals


def test_vector_env_matches_single_env_dynamics():
    cfg = compose_config(["env.reward_shaping=null", GYM])
    vec = make_env(cfg.env, train=True, seed=0, num_envs=2)
    single = make_env(cfg.env, train=True, seed=0, num_envs=1)  # gymnasium seeds copy i with seed + i
    actions = torch.randint(0, 3, (30,))
    td_v, td_s = vec.reset(), single.reset()
    torch.testing.assert_close(td_v["observation"][0], td_s["observation"])
    for a in actions:
        td_v["action"] = torch.stack([a, a])
        td_s["action"] = a
        td_v, td_s = vec.step(td_v)["next"], single.step(td_s)["next"]
        torch.testing.assert_close(td_v["observation"][0], td_s["observation"])


def test_observation_normalisation_maps_bounds_to_unit_box_after_shaping():
    cfg = compose_config(["env.num_envs=1", "env.normalize_observations=true", GYM])
    raw_cfg = compose_config(["env.num_envs=1", "env.normalize_observations=false", GYM])
    torch.manual_seed(0)
    norm = _rollout(make_env(cfg.env, train=True, seed=5), 100)
    torch.manual_seed(0)
    raw = _rollout(make_env(raw_cfg.env, train=True, seed=5), 100)
    low, high = torch.tensor([-1.2, -0.07]), torch.tensor([0.6, 0.07])
    expected = (raw["next", "observation"] - (high + low) / 2) / ((high - low) / 2)
    torch.testing.assert_close(norm["next", "observation"], expected)
    torch.testing.assert_close(norm["next", "reward"], raw["next", "reward"])  # shaping saw the raw state


def test_normalisation_refuses_unbounded_observations():
    import pytest

    from rlpipe.errors import ConfigError

    cfg = compose_config(["env=cartpole", "env.num_envs=1", "env.normalize_observations=true", GYM])
    with pytest.raises(ConfigError, match="bounded observation space"):
        make_env(cfg.env, train=True, seed=0)

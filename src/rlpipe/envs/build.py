"""Environments: Gymnasium envs through TorchRL, with the training-only transforms (reward shaping,
truncation-as-termination) that `conf/env/*.yaml` switch on and off."""

from __future__ import annotations

import logging
import warnings
from collections.abc import Callable
from functools import partial

import gymnasium as gym
import torch
from hydra.utils import instantiate
from omegaconf import DictConfig
from tensordict import TensorDictBase
from torchrl.data import Unbounded
from torchrl.envs import (
    Compose,
    DeviceCastTransform,
    DoubleToFloat,
    EnvBase,
    GymEnv,
    GymWrapper,
    ObservationNorm,
    Transform,
    TransformedEnv,
)

from rlpipe import atari
from rlpipe.errors import ConfigError
from rlpipe.torch_envs import TORCH_ENVS


class MountainCarShaping(Transform):
    """The tutorial's shaping, on the training env only, from Phi(s) = position_coef * (position +
    position_offset) + velocity_coef * |velocity|:

    - `form: bonus` (the tutorial's): r' = r + Phi(s'). It pays for being high and fast in every
      state, so it can change which policy is optimal.
    - `form: potential`: r' = r + gamma * Phi(s') - Phi(s), with Phi = 0 at a terminal state
      (Ng, Harada and Russell 1999): potential-based, so every policy's return changes by -Phi(s0)
      only and the optimal policy is the unshaped one. `gamma` must be the algorithm's.

    Read from the raw observations (MountainCar's observation is its state, cast to float32), as
    the tutorial's gym `RewardWrapper` reads `unwrapped.state` after stepping. TorchRL ships reward
    scaling and clipping but no observation-dependent shaping, hence this class.
    """

    POTENTIAL = "shaping_potential"  # Phi of the raw observation, carried to the next step as an observation

    def __init__(self, position_coef: float = 0.1, position_offset: float = 1.2, velocity_coef: float = 0.1,
                 form: str = "bonus", gamma: float = 1.0):
        super().__init__(in_keys=["observation", "reward"], out_keys=["reward"])
        if form not in ("bonus", "potential"):
            raise ConfigError(f"env.reward_shaping.form={form!r}: must be bonus or potential")
        self.position_coef = position_coef
        self.position_offset = position_offset
        self.velocity_coef = velocity_coef
        self.form = form
        self.gamma = gamma

    def potential(self, obs: torch.Tensor) -> torch.Tensor:
        return self.position_coef * (obs[..., :1] + self.position_offset) + self.velocity_coef * obs[..., 1:2].abs()

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        after = self.potential(next_tensordict.get("observation"))
        if self.form == "bonus":
            shaping = after
        else:
            # Phi(s) from the last step's raw observation: the root observation here has been through
            # the later transforms (e.g. normalisation) already.
            terminated = next_tensordict.get("terminated").to(after.dtype).reshape(after.shape)
            shaping = self.gamma * (1.0 - terminated) * after - tensordict.get(self.POTENTIAL)
            next_tensordict.set(self.POTENTIAL, after)
        next_tensordict.set("reward", next_tensordict.get("reward") + shaping)
        return next_tensordict

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        if self.form == "potential":
            tensordict_reset.set(self.POTENTIAL, self.potential(tensordict_reset.get("observation")))
        return tensordict_reset

    def transform_observation_spec(self, observation_spec):
        if self.form == "potential":
            obs = observation_spec["observation"]
            observation_spec[self.POTENTIAL] = Unbounded(shape=(*obs.shape[:-1], 1), dtype=obs.dtype, device=obs.device)
        return observation_spec


class TruncationAsTermination(Transform):
    """Marks time-limit truncations as terminal, so value targets do not bootstrap through them.

    This is what TF-Agents' `suite_gym.wrap_env` does to gym's TimeLimit `done` (the tutorial's
    training env); TorchRL keeps the two signals apart, which is the correct default.
    """

    def __init__(self):
        super().__init__(in_keys=["terminated", "truncated"], out_keys=["terminated"])

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        next_tensordict.set("terminated", next_tensordict.get("terminated") | next_tensordict.get("truncated"))
        return next_tensordict


def _base_env(cfg: DictConfig, num_envs: int, render_mode: str | None, device: torch.device | None) -> EnvBase:
    """`cfg.backend`: torch (rlpipe/torch_envs.py, the same dynamics batched in torch) or gymnasium.
    Rendering (videos) always goes through Gymnasium."""
    if cfg.get("backend", "gymnasium") == "torch" and render_mode is None:
        if cfg.name not in TORCH_ENVS:
            raise ConfigError(f"env.backend=torch: {cfg.name} has no torch port (those with one: "
                              f"{', '.join(TORCH_ENVS)}); use env.backend=gymnasium")
        return TORCH_ENVS[cfg.name](num_envs=num_envs, max_episode_steps=cfg.max_episode_steps,
                                    device=device or "cpu", **dict(cfg.get("kwargs") or {}))
    return _gym_env(cfg, num_envs, render_mode)


def _route_mujoco_warnings(env_id: str) -> None:
    """MuJoCo 4 prints, on every load of Gymnasium's v5 models, that their `settotalmass` compiler
    attribute is deprecated: once per env copy and again for every evaluation env. That one goes to
    debug logging; any other MuJoCo warning (an unstable simulation's) becomes a Python warning."""
    entry_point = gym.spec(env_id).entry_point
    if not (isinstance(entry_point, str) and entry_point.startswith("gymnasium.envs.mujoco")):
        return
    import mujoco

    def route(message: str) -> None:
        if "'settotalmass' is deprecated" in message:
            logging.getLogger(__name__).debug("MuJoCo: %s", message)
        else:
            warnings.warn(f"MuJoCo: {message}", RuntimeWarning, stacklevel=2)

    mujoco.set_mju_user_warning(route)


def _gym_env(cfg: DictConfig, num_envs: int, render_mode: str | None) -> EnvBase:
    if cfg.get("atari") is not None:  # the ALE env with its per-frame preprocessing (rlpipe/atari.py)
        make_one = partial(atari.make_gym_env, cfg, render_mode)
        if num_envs == 1:
            return GymWrapper(make_one(), categorical_action_encoding=True)
    else:
        _route_mujoco_warnings(cfg.name)
        make = dict(max_episode_steps=cfg.max_episode_steps, render_mode=render_mode, **dict(cfg.get("kwargs") or {}))
        if num_envs == 1:
            return GymEnv(cfg.name, categorical_action_encoding=True, **make)
        make_one = partial(gym.make, cfg.name, **make)
    # Several copies stepped in one call: TorchRL's per-call cost, not the physics, dominates cheap
    # envs (shared/FACTS.md), so a synchronous Gymnasium vector env amortises it. DISABLED autoreset
    # lets TorchRL reset finished copies itself, so `next` always holds the true final observation.
    vector = gym.vector.SyncVectorEnv([make_one] * num_envs, autoreset_mode=gym.vector.AutoresetMode.DISABLED)
    return GymWrapper(vector, categorical_action_encoding=True)


def bounds_normalization(env: EnvBase) -> ObservationNorm:
    """Maps a bounded observation box affinely onto [-1, 1].

    MountainCar's velocity spans +-0.07 against position's 1.8: unscaled, the Q-network barely sees
    the velocity that the optimal policy mostly depends on.
    """
    spec = env.observation_spec["observation"]
    low, high = spec.space.low, spec.space.high
    if not (torch.isfinite(low).all() and torch.isfinite(high).all()):
        raise ConfigError("env.normalize_observations=true needs a bounded observation space; "
                          f"this env's bounds are {low.tolist()} to {high.tolist()}")
    return ObservationNorm(loc=(high + low) / 2, scale=(high - low) / 2, in_keys=["observation"],
                           standard_normal=True)


def make_env(
    cfg: DictConfig, *, train: bool, seed: int | list[int], num_envs: int | None = None,
    render_mode: str | None = None, policy_transforms: Callable[[], list[Transform]] | None = None,
    device: str | torch.device | None = None,
) -> EnvBase:
    """The training env (shaped, `cfg.num_envs` copies) or an evaluation env (true reward).

    `num_envs` overrides the copy count; evaluation uses one copy per episode it runs at once.
    `seed` may list one seed per member (`rlpipe.members`): then every member gets `num_envs`
    copies, member-major, and member k's copy n is seeded `seed[k] + n`, as one seed's run seeds
    its copies; so a member's envs depend on its own seed only.
    Shaping reads the raw observation, so it comes before any normalisation. `policy_transforms`
    makes what the policy needs from the env (`Agent.env_transforms`); it goes last.
    `device`: where the policy runs. Torch-native envs step there; Gymnasium envs step on the CPU
    and each step's tensordict is moved once (TorchRL's `DeviceCastTransform`).
    """
    num_envs = cfg.num_envs if num_envs is None else num_envs
    seeds = [seed] if isinstance(seed, int) else list(seed)
    device = torch.device(device) if device is not None else None
    base = _base_env(cfg, num_envs * len(seeds), render_mode, device)
    transforms = []
    if base.observation_spec["observation"].dtype == torch.float64:  # MuJoCo's: the networks are float32
        transforms.append(DoubleToFloat(in_keys=["observation"], in_keys_inv=[]))
    if train and cfg.get("reward_shaping") is not None:
        transforms.append(instantiate(cfg.reward_shaping))
    if train and cfg.get("truncation_is_terminal", False):
        transforms.append(TruncationAsTermination())
    if cfg.get("normalize_observations", False):
        transforms.append(bounds_normalization(base))
    env_device = base.device or torch.device("cpu")  # a Gymnasium env's TorchRL device may be None: the CPU
    if device is not None and env_device != device:
        transforms.append(DeviceCastTransform(device, env_device))
    if cfg.get("atari") is not None:
        transforms += atari.transforms(cfg, train, vector=num_envs * len(seeds) > 1)
    if policy_transforms is not None:
        transforms += policy_transforms()
    env = TransformedEnv(base, Compose(*transforms))
    if len(seeds) == 1:
        env.set_seed(seeds[0])  # copies seeded seed, seed + 1, ... (Gymnasium's vector seeding)
    else:
        env.reset(seed=[s + n for s in seeds for n in range(num_envs)])
    return env


def observation_size(env: EnvBase) -> int:
    return int(env.observation_spec["observation"].shape[-1])


def is_discrete(spec) -> bool:
    return spec.dtype in (torch.int64, torch.int32, torch.bool) or hasattr(spec, "n")


def continuous_action_spec(env: EnvBase):
    """The env's (unbatched) action spec (rlpipe.algos.make_agent has refused discrete ones for an
    algorithm of continuous actions)."""
    return env.full_action_spec_unbatched["action"]

"""Building an env: the family's base env (rlpipe/envs/family.py), then the transforms every family
shares (float32 observations, reward shaping and truncation-as-termination on the training env,
bounds normalisation, the device cast), the family's own, and the policy's."""

from __future__ import annotations

from collections.abc import Callable

import torch
from hydra.utils import instantiate
from omegaconf import DictConfig
from torchrl.envs import (
    Compose,
    DeviceCastTransform,
    DoubleToFloat,
    EnvBase,
    ObservationNorm,
    Transform,
    TransformedEnv,
)

from rlpipe.envs.keys import env_keys
from rlpipe.envs.registry import family_of
from rlpipe.envs.transforms import TruncationAsTermination
from rlpipe.errors import ConfigError


def bounds_normalization(env: EnvBase) -> ObservationNorm:
    """Maps a bounded observation box affinely onto [-1, 1].

    MountainCar's velocity spans +-0.07 against position's 1.8: unscaled, the Q-network barely sees
    the velocity that the optimal policy mostly depends on.
    """
    key = env_keys(env).observation
    spec = env.observation_spec[key]
    low, high = spec.space.low, spec.space.high
    if not (torch.isfinite(low).all() and torch.isfinite(high).all()):
        raise ConfigError("env.normalize_observations=true needs a bounded observation space; "
                          f"this env's bounds are {low.tolist()} to {high.tolist()}")
    return ObservationNorm(loc=(high + low) / 2, scale=(high - low) / 2, in_keys=[key],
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
    family = family_of(cfg)
    base = family.base_env(cfg, num_envs * len(seeds), render_mode, device)
    transforms = []
    observation = env_keys(base).observation
    if base.observation_spec[observation].dtype == torch.float64:  # MuJoCo's: the networks are float32
        transforms.append(DoubleToFloat(in_keys=[observation], in_keys_inv=[]))
    if train and cfg.get("reward_shaping") is not None:
        transforms.append(instantiate(cfg.reward_shaping))
    if train and cfg.get("truncation_is_terminal", False):
        transforms.append(TruncationAsTermination())
    if cfg.get("normalize_observations", False):
        transforms.append(bounds_normalization(base))
    env_device = base.device or torch.device("cpu")  # a Gymnasium env's TorchRL device may be None: the CPU
    if device is not None and env_device != device:
        transforms.append(DeviceCastTransform(device, env_device))
    transforms += family.transforms(cfg, base, train, num_envs * len(seeds))
    if policy_transforms is not None:
        transforms += policy_transforms()
    env = TransformedEnv(base, Compose(*transforms))
    if len(seeds) == 1:
        env.set_seed(seeds[0])  # copies seeded seed, seed + 1, ... (Gymnasium's vector seeding)
    else:
        env.reset(seed=[s + n for s in seeds for n in range(num_envs)])
    return env


def observation_size(env: EnvBase) -> int:
    return int(env.observation_spec[env_keys(env).observation].shape[-1])


def is_discrete(spec) -> bool:
    return spec.dtype in (torch.int64, torch.int32, torch.bool) or hasattr(spec, "n")


def continuous_action_spec(env: EnvBase):
    """The env's (unbatched) action spec (rlpipe.algos.make_agent has refused discrete ones for an
    algorithm of continuous actions)."""
    return env.full_action_spec_unbatched[env.action_key]

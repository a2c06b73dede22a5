"""Observation normalisation by statistics (`env.observation_stats_steps`): each member's mean and
std of its observations under a uniform random policy, measured once before training on its own
training copies and frozen for the run. Frozen, they are part of the policy: evaluation, videos, a
loaded or shipped agent and `init_from` all see the same normalisation (they are saved with it).

TorchRL's `ObservationNorm.init_stats` measures the same for one agent, but keeps one statistic over
every copy in the batch and draws its random actions from the global RNG: with several members in
one batch, each member's statistics would depend on the others. Here each member's come from its own
copies and from random actions drawn with its own seed. (TorchRL's running `VecNorm` keeps
changing under the agent, and shares one statistic across members too.)
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

import torch
from omegaconf import DictConfig
from tensordict.utils import NestedKey
from torchrl.envs import ObservationNorm, Transform

from rlpipe import running_norm
from rlpipe.agent import Agent

MIN_SCALE = 1e-2  # an observation a random policy never moves (e.g. a constant) is centred, not blown up


class MemberObservationNorm(ObservationNorm):
    """`ObservationNorm` with one (loc, scale) per member, [K, D]: the env's copies are member-major,
    so its observations (and the observation spec's bounds) are read as [K, copies, D]. `clip`
    ([K, 1], or None): the normalised values are clipped to +-clip (running statistics', frozen:
    rlpipe/running_norm.py)."""

    def __init__(self, loc: torch.Tensor, scale: torch.Tensor, key: NestedKey, clip: torch.Tensor | None = None):
        super().__init__(loc=loc, scale=scale, in_keys=[key], standard_normal=True)
        self.clip = clip

    def _apply_transform(self, obs: torch.Tensor) -> torch.Tensor:
        members, size = self.loc.shape
        x = obs.reshape(members, -1, size)
        y = (x - self.loc.to(x)[:, None]) / self.scale.to(x)[:, None]
        if self.clip is not None:
            bound = self.clip.to(x)[:, None]
            y = torch.maximum(torch.minimum(y, bound), -bound)
        return y.reshape(obs.shape)


def measure(env_cfg: DictConfig, seeds: list[int], steps: int) -> dict[str, torch.Tensor]:
    """Each member's observation mean and std over `steps` random steps of its `env_cfg.num_envs`
    training copies (seeded as training seeds them); episodes reset as they end. {"loc", "scale"}: [K, D]."""
    from rlpipe.envs import env_keys, is_discrete, make_env

    env = make_env(env_cfg, train=True, seed=seeds)
    keys = env_keys(env)
    spec = env.action_spec
    copies = env_cfg.num_envs
    draws = [torch.Generator().manual_seed(s) for s in seeds]  # member k's actions: its seed's alone
    event = spec.shape[len(env.batch_size):]  # one copy's action shape
    td = env.reset()
    seen = [td[keys.observation].reshape(len(seeds), copies, -1)]
    for _ in range(steps):
        u = torch.cat([torch.rand((copies, *event), generator=g) for g in draws])
        if is_discrete(spec):
            action = (u * spec.space.n).long().clamp_max(spec.space.n - 1)
        else:
            action = spec.space.low + (spec.space.high - spec.space.low) * u
        td[keys.action] = action.reshape(spec.shape).to(spec.dtype)
        _, td = env.step_and_maybe_reset(td)
        seen.append(td[keys.observation].reshape(len(seeds), copies, -1))
    env.close()
    obs = torch.stack(seen, 1).reshape(len(seeds), -1, seen[0].shape[-1]).double()
    return {"loc": obs.mean(1).float(), "scale": obs.std(1).clamp_min(MIN_SCALE).float()}


def _transforms(loc: torch.Tensor, scale: torch.Tensor, clip: torch.Tensor | None, key: NestedKey,
                algorithm: Callable | None) -> list[Transform]:
    return [MemberObservationNorm(loc, scale, key, clip), *(algorithm() if algorithm is not None else [])]


def attach(agent: Agent, stats: dict[str, torch.Tensor]) -> None:
    """The agent's frozen statistics ([K, D], or [D] for one member), which every env its policy
    acts in normalises by (`policy_transforms`)."""
    agent.observation_stats = {key: value.reshape(agent.members, -1).clone() for key, value in stats.items()}


def policy_transforms(agent: Agent, training: bool = False,
                      member: int | None = None) -> Callable[[], list[Transform]] | None:
    """What every env the agent's policy acts in needs, as a factory (worker processes build their
    own envs): the observation normalisation first (the running normaliser, which only the training
    env's transforms update; or the frozen statistics), then the algorithm's own transforms
    (`Agent.env_transforms`). `member`: an env of member k's alone (a video of one member)."""
    algorithm = agent.env_transforms
    if agent.running_norm is not None:
        members = None if member is None else slice(member, member + 1)
        return partial(running_norm.transforms, agent.running_norm, training, members, agent.keys, algorithm)
    if agent.observation_stats is None:
        return algorithm
    pick = slice(None) if member is None else slice(member, member + 1)
    stats = agent.observation_stats
    clip = stats.get("clip")
    return partial(_transforms, stats["loc"][pick], stats["scale"][pick], None if clip is None else clip[pick],
                   agent.keys.observation, algorithm)


def member_stats(agent: Agent, k: int) -> dict[str, torch.Tensor] | None:
    """Member k's statistics ([D] each), as a one-seed run saves them; None without."""
    if agent.running_norm is not None:
        return agent.running_norm.frozen_stats(agent.running_norm.snapshot(k))
    if agent.observation_stats is None:
        return None
    return {key: value[k].clone() for key, value in agent.observation_stats.items()}

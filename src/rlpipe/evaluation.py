"""Policy evaluation: whole episodes on the unshaped env, several at once."""

from __future__ import annotations

import torch
from torchrl.envs import EnvBase, ExplorationType, set_exploration_type
from torchrl.modules import RandomPolicy


@torch.no_grad()
def episode_returns(env: EnvBase, policy, max_episode_steps: int) -> torch.Tensor:
    """The return of the first episode of each env copy, all copies stepped together.

    Copies that finish early are reset by TorchRL and run on; only rewards up to each copy's first
    `done` count, and the time limit guarantees every copy has one within `max_episode_steps`.
    """
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        rollout = env.rollout(max_episode_steps, policy, break_when_any_done=False)
    if rollout.batch_dims == 1:  # a single, unbatched env
        rollout = rollout.unsqueeze(0)
    done = rollout["next", "done"].reshape(rollout.shape).int()
    reward = rollout["next", "reward"].reshape(rollout.shape)
    in_first_episode = (done.cumsum(-1) - done) == 0
    if not bool(done.any(-1).all()):
        raise RuntimeError(f"an evaluation episode ran past max_episode_steps={max_episode_steps}")
    return (reward * in_first_episode).sum(-1)


def random_policy(env: EnvBase) -> RandomPolicy:
    return RandomPolicy(env.full_action_spec)

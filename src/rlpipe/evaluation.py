"""Policy evaluation: whole episodes on the unshaped env, several at once."""

from __future__ import annotations

import torch
from torchrl.envs import EnvBase, ExplorationType, set_exploration_type
from torchrl.modules import RandomPolicy


@torch.no_grad()
def run_episodes(env: EnvBase, policy, max_episode_steps: int) -> dict[str, torch.Tensor]:
    """The first episode of each env copy, all copies stepped together: its return, length, and
    whether it ended by termination (goal, crash, landing) rather than the time limit.

    Copies that finish early are reset by TorchRL and run on; only steps up to each copy's first
    `done` count, and the time limit guarantees every copy has one within `max_episode_steps`.
    """
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        rollout = env.rollout(max_episode_steps, policy, break_when_any_done=False)
    if rollout.batch_dims == 1:  # a single, unbatched env
        rollout = rollout.unsqueeze(0)
    done = rollout["next", "done"].reshape(rollout.shape).int()
    if not bool(done.any(-1).all()):
        raise RuntimeError(f"an evaluation episode ran past max_episode_steps={max_episode_steps}")
    in_first_episode = (done.cumsum(-1) - done) == 0
    last_step = done.argmax(-1, keepdim=True)  # index of each copy's first done
    terminated = rollout["next", "terminated"].reshape(rollout.shape).gather(-1, last_step).squeeze(-1)
    return {"returns": (rollout["next", "reward"].reshape(rollout.shape) * in_first_episode).sum(-1),
            "lengths": last_step.squeeze(-1) + 1, "terminated": terminated.bool()}


def episode_returns(env: EnvBase, policy, max_episode_steps: int) -> torch.Tensor:
    return run_episodes(env, policy, max_episode_steps)["returns"]


def episode_std(returns: torch.Tensor, dim: int = -1) -> torch.Tensor:
    """The returns' sample std over episodes along `dim`; 0 for a single episode (which has no
    spread), without torch's degrees-of-freedom warning."""
    return returns.std(dim) if returns.shape[dim] > 1 else torch.zeros_like(returns.mean(dim))


def successes(episodes: dict[str, torch.Tensor], success) -> torch.Tensor:
    """Per-episode success as the env config defines it (`env.success`): `terminated` (MountainCar
    reached the goal), `truncated` (CartPole balanced to the time limit), or a minimum return
    (LunarLander: 200, a landing the env scores as solved)."""
    if success == "terminated":
        return episodes["terminated"]
    if success == "truncated":
        return ~episodes["terminated"]
    return episodes["returns"] >= float(success)


def random_policy(env: EnvBase) -> RandomPolicy:
    return RandomPolicy(env.full_action_spec)

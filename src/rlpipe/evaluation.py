"""Policy evaluation: whole episodes on the unshaped env, several at once."""

from __future__ import annotations

import torch
from torchrl.envs import EnvBase, ExplorationType, set_exploration_type
from torchrl.modules import RandomPolicy

from rlpipe.envs.keys import env_keys


@torch.no_grad()
def run_episodes(env: EnvBase, policy, max_episode_steps: int, seed: list[int] | None = None,
                 to_limit: bool = False) -> dict[str, torch.Tensor]:
    """The first episode of each env copy, all copies stepped together: its return, length, and
    whether it ended by termination (goal, crash, landing) rather than the time limit.

    Copies that finish early are reset by TorchRL and run on until every copy has finished one
    episode; only steps up to each copy's first `done` count, and the time limit guarantees every
    copy has one within `max_episode_steps`. Stepped here rather than by `env.rollout`, which keeps
    every step (an Atari game's 27,000 steps of 84x84x4 frames are 1.5 GB per copy) and runs to
    `max_episode_steps` whatever the copies did. `seed`: one per copy, reset with (then each copy's
    episode depends on its seed alone, not on how long the other copies' episodes ran before).
    `to_limit`: step `max_episode_steps` all the same (`trainer.eval_seeds=continued`: each copy's
    stream then advances by the same number of steps at every evaluation).
    """
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        td = env.reset() if seed is None else env.reset(seed=seed if len(seed) > 1 else seed[0])
        copies = max(env.batch_size.numel(), 1)
        returns = torch.zeros(copies, dtype=torch.float64)
        lengths = torch.zeros(copies, dtype=torch.int64)
        terminated = torch.zeros(copies, dtype=torch.bool)
        finished = torch.zeros(copies, dtype=torch.bool)
        keys = env_keys(env)
        reward, done_key, terminated_key = (keys.next(k) for k in (keys.reward, keys.done, keys.terminated))
        for _ in range(max_episode_steps):
            td, next_td = env.step_and_maybe_reset(policy(td))
            running = ~finished
            returns += td[reward].reshape(copies).double() * running
            lengths += running
            done = td[done_key].reshape(copies)
            terminated |= td[terminated_key].reshape(copies) & done & running
            finished |= done
            if bool(finished.all()) and not to_limit:
                break
            td = next_td
    if not bool(finished.all()):
        raise RuntimeError(f"an evaluation episode ran past max_episode_steps={max_episode_steps}")
    return {"returns": returns.float(), "lengths": lengths, "terminated": terminated}


def episode_returns(env: EnvBase, policy, max_episode_steps: int, seed: list[int] | None = None,
                    to_limit: bool = False) -> torch.Tensor:
    return run_episodes(env, policy, max_episode_steps, seed, to_limit)["returns"]


def evaluation_seeds(seeds: list[int], iteration: int, episodes: int) -> list[int]:
    """The copies' seeds of the periodic evaluation at `iteration`: member k's episode n is seeded
    eval_k + iteration * episodes + n (eval_k: its `eval` purpose seed, rlpipe/seeding.py), so
    each evaluation's episodes depend on the member's seed and the iteration only. (An evaluation
    steps until its slowest copy's episode ends, so a copy's stream after it would depend on the
    other copies, other members' included.)"""
    from rlpipe.seeding import purpose_seeds

    return [s + iteration * episodes + n for s in purpose_seeds(seeds, "eval") for n in range(episodes)]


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

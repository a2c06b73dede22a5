"""A2C: a stochastic actor and a state-value critic trained on each fresh batch with TorchRL's
`A2CLoss`; returns and advantages come from its GAE value estimator (lambda=1: discounted returns
over the segment, bootstrapped with the critic unless terminal). Configured by rlpipe/schema.py's
`A2CConfig` (every key's default, doc and range)."""

from __future__ import annotations

from functools import partial

from omegaconf import DictConfig
from tensordict.utils import NestedKey
from torchrl.envs import EnvBase
from torchrl.modules import set_recurrent_mode
from torchrl.objectives import A2CLoss, ValueEstimators

from rlpipe.agent import Agent
from rlpipe.envs import EnvKeys, env_keys
from rlpipe.policies import RECURRENT, actor_critic, first_layer_l2, recurrent_env_transforms
from rlpipe.schedules import adam_with_decay


class SegmentA2CLoss(A2CLoss):
    """`A2CLoss` for recurrent actors: each [..., T] segment is re-run through the cell from the state
    stored at its first step, resetting where `is_init` marks an episode start (TorchRL's recurrent
    mode), so the log-probabilities are those the collector sampled with."""

    def forward(self, tensordict):
        with set_recurrent_mode(True):
            return super().forward(tensordict)


def bootstrap_from_last_state(batch, observation: NestedKey):
    """The report's code bootstraps each segment with V(s_{T-1}), the last state acted in, where the
    return needs V(s_T), the state after the last step: replays that off-by-one for its experiment.
    A new entry, not an in-place write: the collector reuses its buffers for the next segment."""
    next_observation = EnvKeys.next(observation)
    last_state = batch[next_observation].clone()
    last_state[..., -1, :] = batch[observation][..., -1, :]
    out = batch.exclude(next_observation)
    out.set(next_observation, last_state)
    return out


def make_agent(cfg: DictConfig, env: EnvBase, iterations: int, seeds: list[int] | None = None,
               device: str = "cpu") -> Agent:
    """`seeds`: one per member (rlpipe/members.py); None: one agent from the global RNG. `env` is
    one member's training env. Networks are initialised on the CPU, then moved to `device`."""
    recurrent = cfg.actor.network in RECURRENT
    members = 1 if seeds is None else len(seeds)
    actor, critic = actor_critic(cfg, env, seeds)

    # Unreduced: the trainer takes each member's mean (rlpipe.members.member_loss).
    loss = (SegmentA2CLoss if recurrent else A2CLoss)(
        actor, critic, entropy_coeff=cfg.entropy_coef, critic_coeff=cfg.critic_coef,
        loss_critic_type=cfg.loss_critic_type, reduction="none",
    )
    loss.make_value_estimator(ValueEstimators.GAE, gamma=cfg.gamma, lmbda=cfg.gae_lambda)
    loss.to(device)
    # One Adam over two parameter groups is two independent Adams: the update is per parameter.
    groups = [{**g, "lr": cfg.actor.lr} for g in first_layer_l2(actor, cfg.actor.l2)]
    groups += [{**g, "lr": cfg.critic.lr} for g in first_layer_l2(critic, cfg.critic.l2)]
    optimizer, schedules = adam_with_decay(groups, cfg.lr_end_factor, iterations * cfg.updates_per_batch)
    return Agent(
        policy=actor, collect_policy=actor, loss=loss, optimizer=optimizer,
        frames_per_batch=cfg.num_steps * env.batch_size.numel() * members, schedules=schedules, members=members,
        updates_per_batch=cfg.updates_per_batch, max_grad_norm=cfg.max_grad_norm,
        # Recurrent actors need every env they act in to mark episode starts and hold their state.
        env_transforms=partial(recurrent_env_transforms, actor) if recurrent else None,
        compilable=not recurrent,  # compiled, recurrent mode recompiles on every batch
        postproc=partial(bootstrap_from_last_state, observation=env_keys(env).observation)
        if cfg.bootstrap == "last_state" else None,
    )

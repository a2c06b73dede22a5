"""PPO: the actor-critic networks A2C uses (rlpipe/policies.py), TorchRL's `ClipPPOLoss`, and
advantages from TorchRL's `GAE`, computed once per fresh batch (as SB3 and CleanRL do). Each
iteration trains `num_epochs` passes of shuffled minibatches over that batch. Configured by
rlpipe/schema.py's `PPOConfig`: SB3's PPO defaults unless a tuned config says otherwise.
"""

from __future__ import annotations

import torch
from omegaconf import DictConfig
from tensordict import TensorDictBase
from tensordict.nn import TensorDictSequential
from torchrl.envs import EnvBase
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

from rlpipe.agent import Agent
from rlpipe.envs import EnvKeys, env_keys
from rlpipe.policies import actor_critic, state_value_fn
from rlpipe.schedules import LinearAnneal, adam_with_decay


def gae_advantage(cfg: DictConfig, actor, critic, keys: EnvKeys):
    """GAE over each fresh batch (`Agent.advantage`), and the estimator, which reads episode ends."""
    state_value = state_value_fn(actor, critic)
    estimator = GAE(gamma=cfg.gamma, lmbda=cfg.gae_lambda, value_network=None, average_gae=False)
    gae = torch.compiler.disable(estimator)
    value_key = critic.out_keys[-1]
    shared_encoder = cfg.get("encoder") is not None

    def advantage(batch: TensorDictBase) -> TensorDictBase:
        """GAE over the fresh batch. The critic's values of every observation and next observation
        are computed here, where the trainer compiles them (rlpipe/update.py `make_advantage`), each
        as one call like GAE's own; TorchRL's GAE then reads them and runs eagerly (a graph break:
        compiling it too costs far more compile time than it saves). With a shared encoder (pixels)
        the collector wrote each step's value already (`collect_policy`), and `next_state_values`
        reuses them."""
        if shared_encoder:
            batch.set(("next", value_key), next_state_values(batch))
        else:
            batch.set(value_key, state_value(batch[keys.observation]))
            batch.set(("next", value_key), state_value(batch[keys.next(keys.observation)]))
        return gae(batch)

    @torch.compiler.disable  # its branch on the data; the critic runs on a few frames here
    def next_state_values(batch: TensorDictBase) -> torch.Tensor:
        """V(s_t+1) from the collected V(s_t) shifted by a step, and the critic on the last next
        observations only. That is exact where step t+1 continues step t's episode; where a copy
        was reset after step t its value is not V(s_t+1), which only a truncated end reads (a
        terminated one does not bootstrap): then all next values are computed (rare: Atari's
        108,000-frame cap). The critic on every next frame is a large part of a pixel iteration
        (docs/algorithms/ppo.md)."""
        truncated = batch[keys.next(keys.truncated)][:, :-1]
        next_observation = batch[keys.next(keys.observation)]
        if bool(truncated.any()):
            return state_value(next_observation)
        values = batch[value_key]
        return torch.cat([values[:, 1:], state_value(next_observation[:, -1:])], 1)

    return advantage, estimator


def epoch_minibatches(cfg: DictConfig, loss, actor, critic, members: int):
    """`Agent.minibatches`: `num_epochs` passes over the batch ([K * N copies, T], member-major, with
    its advantages), each a fresh permutation of every member's own frames: minibatch j holds
    `batch_size` frames of each member, with only the entries the loss reads (indexing all of them
    costs several times more)."""
    def needed() -> list:  # the loss's keys as they stand when training starts (rlpipe.algos.make_agent sets them)
        keys = loss.tensor_keys
        # (A value head on a shared encoder reads the `hidden` that the actor writes in the loss.)
        return list(dict.fromkeys([*actor.in_keys, *(k for k in critic.in_keys if k not in actor.out_keys),
                                   keys.action, keys.sample_log_prob, keys.advantage, keys.value_target, keys.value]))

    def minibatches(batch: TensorDictBase):
        flat = batch.select(*needed()).reshape(-1)
        per_member = flat.numel() // members
        offsets = torch.arange(members, device=flat.device).unsqueeze(1) * per_member
        for _ in range(cfg.num_epochs):
            # TorchRL's SamplerWithoutReplacement draws one permutation over the whole storage; each
            # member needs its own over its own frames, from the run's stream.
            order = torch.rand(members, per_member, device=flat.device).argsort(1) + offsets
            for chunk in order.split(cfg.batch_size, dim=1):
                minibatch = flat[chunk.reshape(-1)]
                if cfg.normalize_advantage:
                    adv = minibatch["advantage"].reshape(members, -1)
                    adv = (adv - adv.mean(1, keepdim=True)) / (adv.std(1, keepdim=True) + 1e-8)
                    minibatch.set("advantage", adv.reshape(minibatch["advantage"].shape))
                yield minibatch

    return minibatches


def make_agent(cfg: DictConfig, env: EnvBase, iterations: int, seeds: list[int] | None = None,
               device: str = "cpu") -> Agent:
    """`iterations`: the trainer's, each one fresh batch of `num_steps` steps per env copy and
    `num_epochs x (frames per member / batch_size)` gradient steps. `seeds`: one per member."""
    members = 1 if seeds is None else len(seeds)
    frames = cfg.num_steps * env.batch_size.numel()  # per member and batch (PPOConfig's rules: a multiple)
    steps_per_batch = cfg.num_epochs * (frames // cfg.batch_size)

    actor, critic = actor_critic(cfg, env, seeds)
    # Unreduced: the trainer takes each member's mean (rlpipe.members.member_loss). Advantages are
    # normalised per member (epoch_minibatches), not by the loss: its normalisation would mix the members.
    loss = ClipPPOLoss(actor, critic, clip_epsilon=cfg.clip_epsilon, entropy_coeff=cfg.entropy_coef,
                       critic_coeff=cfg.critic_coef, loss_critic_type=cfg.loss_critic_type,
                       clip_value=cfg.clip_value, normalize_advantage=False, reduction="none")
    # ClipPPOLoss keeps clip_value as a tensor buffer and branches on it (`if self.clip_value:`): a
    # data-dependent branch, which splits the compiled loss into several graphs (torch._dynamo.explain),
    # each with its guards. A Python float in the instance dict shadows the buffer (the state dict keeps it).
    if loss.clip_value is not None:
        loss.__dict__["clip_value"] = float(loss.clip_value)
    advantage, estimator = gae_advantage(cfg, actor, critic, env_keys(env))
    loss.to(device)
    # A shared encoder (pixels) is the actor's: it trains at the actor's rate.
    groups = [{"params": list(actor.parameters()), "lr": cfg.actor.lr},
              {"params": list(critic.parameters()), "lr": cfg.critic.lr}]
    total_steps = iterations * steps_per_batch
    optimizer, schedules = adam_with_decay(groups, cfg.lr_end_factor, total_steps, eps=1e-5)  # eps: SB3's, CleanRL's
    if cfg.clip_end_factor != 1.0:
        schedules.append(LinearAnneal(loss.clip_epsilon, cfg.clip_epsilon, cfg.clip_epsilon * cfg.clip_end_factor,
                                      total_steps))
    # A shared encoder's value head reads the `hidden` the actor writes: the collector acts and
    # records each step's value in one pass (as SB3 and CleanRL do), for `advantage`.
    collect_policy = TensorDictSequential(actor, critic) if cfg.get("encoder") is not None else actor
    return Agent(
        policy=actor, collect_policy=collect_policy, loss=loss, optimizer=optimizer,
        frames_per_batch=frames * members, updates_per_batch=steps_per_batch, schedules=schedules,
        members=members, max_grad_norm=cfg.max_grad_norm, advantage=advantage,
        minibatches=epoch_minibatches(cfg, loss, actor, critic, members),
        episode_end_readers=[estimator],  # the loss reads no episode ends: GAE does
        module_guards=False,  # ClipPPOLoss is one graph (clip_value above)
        metrics=lambda: {"clip_epsilon": float(loss.clip_epsilon)} if cfg.clip_end_factor != 1.0 else {},
    )

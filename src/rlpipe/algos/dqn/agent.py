"""DQN: a Q-network, epsilon-greedy collection, TorchRL's `DQNLoss` over a FIFO replay buffer, and
a hard (or soft) target-network update; with the family's options, each one config key
(rlpipe/schema.py's `DQNConfig`): double DQN, dueling heads, n-step returns, prioritized replay, C51 (TorchRL's
`DistributionalDQNLoss`) and noisy layers (TorchRL's `NoisyLinear`); all at once is Rainbow. Pixels
(Atari): the heads sit on an image encoder (`q_network.encoder`, the Nature CNN), and the replay
stores each frame once (rlpipe/frame_replay.py)."""

from __future__ import annotations

from functools import partial

import torch
from omegaconf import DictConfig
from torch import nn
from torchrl.envs import EnvBase, ExplorationType
from torchrl.modules import DistributionalQValueActor, EGreedyModule, NoisyLinear, QValueActor, reset_noise
from torchrl.objectives import DistributionalDQNLoss, DQNLoss, HardUpdate, SoftUpdate, ValueEstimators

from rlpipe.agent import Agent
from rlpipe.envs import env_keys, observation_size
from rlpipe.envs.atari import END_OF_LIFE, LIFE_TERMINATED
from rlpipe.errors import ConfigError
from rlpipe.exploration import EpsilonGreedyQPolicy, LinearEGreedyModule
from rlpipe.frame_replay import FrameReplayBuffer
from rlpipe.members import build_members
from rlpipe.networks import (
    ENCODERS,
    DistributionalQNetwork,
    DuelingQNetwork,
    EncodedQNetwork,
    init_tf_agents_q_network,
    mlp,
)
from rlpipe.prioritized import PrioritizedMemberSampler
from rlpipe.replay import transition_postproc, transition_replay_buffer
from rlpipe.schedules import LinearAnneal, adam_with_decay


def q_value_actor(cfg: DictConfig, env: EnvBase, seeds: list[int] | None):
    """The greedy policy over `cfg.q_network` (one per member, stacked), and the network itself."""
    action_spec = env.full_action_spec_unbatched[env.action_key]
    actions, cells = int(action_spec.n), list(cfg.q_network.num_cells)
    dist = cfg.distributional
    atoms = dist.atoms if dist.enabled else None
    linear = partial(NoisyLinear, std_init=cfg.q_network.noisy_std) if cfg.q_network.noisy else nn.Linear
    keys = env_keys(env)
    observation = env.observation_spec[keys.observation]
    encoder_name = cfg.q_network.get("encoder")
    if observation.dtype == torch.uint8 and encoder_name is None:  # pixels: stacked frames [stack, H, W]
        raise ConfigError("pixel observations (uint8 frames) need an image encoder: algo.q_network.encoder=nature_cnn")

    def q_network():
        encoder = ENCODERS[encoder_name](observation.shape[-3], observation.shape[-1]) if encoder_name else None
        features = encoder.out_features if encoder else observation_size(env)
        if cfg.q_network.dueling:
            head = DuelingQNetwork(features, actions, cells, atoms=atoms, linear=linear)
        else:
            head = mlp(features, actions * (atoms or 1), cells, linear=linear)
            head = DistributionalQNetwork(head, atoms, actions) if atoms else head
        if cfg.q_network.init == "tf_agents":
            init_tf_agents_q_network(head, cfg.q_network.output_weight_range, cfg.q_network.output_bias)
        return EncodedQNetwork(encoder, head) if encoder else head

    net = build_members(q_network, seeds)
    if atoms:  # greedy in the distribution's mean over the support
        support = torch.linspace(dist.v_min, dist.v_max, atoms)
        return DistributionalQValueActor(net, support=support, in_keys=[keys.observation], spec=action_spec), net
    return QValueActor(net, in_keys=[keys.observation], action_key=keys.action, spec=action_spec), net


def epsilon_greedy(cfg: DictConfig, q_actor, action_spec, action_key):
    """The collect policy, the annealed epsilon module (a schedule) and the constant floor."""
    x = cfg.exploration
    exploration = LinearEGreedyModule(action_spec, eps_init=float(x.eps_init), eps_end=float(x.eps_end),
                                      annealing_num_steps=x.annealing_steps, action_key=action_key)
    explorers = [exploration]
    floor = float(x.base_epsilon)
    if floor > 0:
        # The tutorial wraps its decaying epsilon around TF-Agents' own 0.1-greedy collect policy:
        # random with prob eps(t), else random with prob `floor`. Two EGreedy layers are exactly that.
        explorers.insert(0, EGreedyModule(action_spec, eps_init=floor, eps_end=floor,  # constant: never stepped
                                          action_key=action_key))
    return EpsilonGreedyQPolicy(q_actor, *explorers), exploration, floor


def q_loss(cfg: DictConfig, q_actor, action_spec):
    """TorchRL's DQN loss (C51's with `distributional`), unreduced (the trainer takes each member's
    mean: rlpipe.members.member_loss), and its target updater."""
    if cfg.distributional.enabled:  # its n-step targets come from steps_to_next_obs too; no pluggable estimator
        loss = DistributionalDQNLoss(q_actor, gamma=cfg.gamma, delay_value=True, reduction="none")
    else:
        loss = DQNLoss(q_actor, loss_function=cfg.loss_function, delay_value=True, double_dqn=cfg.double_dqn,
                       action_space=action_spec, reduction="none")
        loss.make_value_estimator(ValueEstimators.TD0, gamma=cfg.gamma)
    if cfg.target_update.tau is not None:
        return loss, SoftUpdate(loss, tau=cfg.target_update.tau)
    # TorchRL's HardUpdate copies when its counter, which runs 0..interval, equals interval: every
    # interval + 1 steps. TF-Agents' target_update_period=N copies every N steps.
    return loss, HardUpdate(loss, value_network_update_interval=cfg.target_update.period - 1)


def q_replay(cfg: DictConfig, env: EnvBase, members: int, device: str, sampler):
    """The replay buffer and the collector's postproc: a frame replay for pixels, else transitions."""
    observation = env.observation_spec[env_keys(env).observation]
    action_spec = env.full_action_spec_unbatched[env.action_key]
    if observation.dtype != torch.uint8:
        return (transition_replay_buffer(cfg.buffer_size, cfg.batch_size, cfg.updates_per_batch, members, device,
                                         n_steps=cfg.n_steps, gamma=cfg.gamma, sampler=sampler, env=env),
                transition_postproc(cfg.n_steps, env))
    if cfg.prioritized_replay.enabled or cfg.n_steps > 1:
        raise ConfigError("pixel observations' frame replay (rlpipe/frame_replay.py) draws uniform one-step "
                          "transitions: set algo.prioritized_replay.enabled=false and algo.n_steps=1")
    eol = (END_OF_LIFE, LIFE_TERMINATED) if END_OF_LIFE in env.observation_spec.keys() else ()
    replay = FrameReplayBuffer(cfg.buffer_size, cfg.batch_size, cfg.updates_per_batch, members,
                               observation.shape[-2:], observation.shape[-3], action_spec.shape,
                               action_spec.dtype, extra_keys=eol, device=device)
    return replay, None  # None: the buffer takes the collector's [copies, time] batches


def make_agent(cfg: DictConfig, env: EnvBase, iterations: int, seeds: list[int] | None = None,
               device: str = "cpu") -> Agent:
    """`iterations`: the trainer's, each one batch and `updates_per_batch` gradient steps. `seeds`:
    one per member (rlpipe/members.py); None: one agent from the global RNG. Networks
    are initialised on the CPU (the same weights on every device), then moved to `device` with the
    replay storage."""
    action_spec = env.full_action_spec_unbatched[env.action_key]  # discrete (rlpipe.algos.make_agent checked)
    members = 1 if seeds is None else len(seeds)
    q_actor, net = q_value_actor(cfg, env, seeds)
    collect_policy, exploration, floor = epsilon_greedy(cfg, q_actor, action_spec, env.action_key)
    loss, target_updater = q_loss(cfg, q_actor, action_spec)
    noisy, per = cfg.q_network.noisy, cfg.prioritized_replay
    if noisy:  # TorchRL runs losses DETERMINISTIC, where noisy layers use their means: no noise, no scale learned
        loss.deterministic_sampling_mode = ExplorationType.RANDOM
    loss.to(device)
    collect_policy.to(device)
    steps = iterations * cfg.updates_per_batch
    optimizer, lr_decay = adam_with_decay(loss.parameters(), cfg.lr_end_factor, steps, lr=cfg.lr)
    schedules = [exploration, *lr_decay]
    sampler = None
    if per.enabled:
        sampler = PrioritizedMemberSampler(members, cfg.buffer_size * members, per.alpha, per.beta, per.eps)
        schedules.append(LinearAnneal(sampler.beta, per.beta, 1.0, steps))
    replay_buffer, postproc = q_replay(cfg, env, members, device, sampler)

    def after_update(minibatch):
        if per.enabled:  # DQNLoss writes the squared TD error (priority: |TD error|), C51 its cross-entropy
            error = minibatch["td_error"]  # (Rainbow's priority)
            replay_buffer.update_priority(minibatch["index"], error if cfg.distributional.enabled else error.sqrt())
        if noisy:  # new weight noise after every gradient step (Fortunato et al.), for acting and the next loss
            net.apply(reset_noise)

    def metrics() -> dict[str, float]:
        # Probability that the collector acts uniformly at random (the schedule plus any floor).
        eps = float(exploration.eps)
        return {"epsilon": eps + (1.0 - eps) * floor}

    return Agent(
        policy=q_actor, collect_policy=collect_policy, loss=loss, optimizer=optimizer,
        frames_per_batch=cfg.frames_per_batch * members, updates_per_batch=cfg.updates_per_batch, members=members,
        replay_buffer=replay_buffer, init_random_frames=cfg.init_random_frames * members,
        target_updater=target_updater, schedules=schedules, max_grad_norm=cfg.max_grad_norm, metrics=metrics,
        postproc=postproc, after_update=after_update if per.enabled or noisy else None,
    )

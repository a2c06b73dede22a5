"""SAC: a tanh-Normal actor, two Q-networks with soft-updated targets and a learned entropy
temperature, trained by TorchRL's `SACLoss` over a FIFO replay buffer after a uniform random
warm-up. Configured by rlpipe/schema.py's `SACConfig` (SB3's SAC defaults unless a tuned config says
otherwise).
"""

from __future__ import annotations

import torch
from omegaconf import DictConfig
from tensordict.nn import NormalParamExtractor, TensorDictModule, TensorDictSequential
from torch import nn
from torchrl.envs import EnvBase, InitTracker
from torchrl.modules import OrnsteinUhlenbeckProcessModule, ProbabilisticActor, TanhNormal
from torchrl.objectives import SACLoss, SoftUpdate, ValueEstimators

from rlpipe.agent import Agent
from rlpipe.envs import continuous_action_spec, env_keys, observation_size
from rlpipe.members import build_members
from rlpipe.networks import mlp, state_action_value_network
from rlpipe.replay import transition_postproc, transition_replay_buffer
from rlpipe.schedules import adam_with_decay


class MemberSACLoss(SACLoss):
    """`SACLoss` with one entropy temperature per member: `log_alpha` is [K, 1] and batches come as
    [K, M]. TorchRL's temperature is one scalar; its two uses see log-probabilities shaped [K, M] (the
    actor loss) and [K, M, 1] (the target), hence the temperature's shape per use."""

    def __init__(self, *args, members: int, **kwargs):
        super().__init__(*args, **kwargs)
        self.log_alpha = nn.Parameter(self.log_alpha.detach().expand(members, 1).clone())
        self._in_target = False

    @property
    def _alpha(self):
        with torch.no_grad():
            alpha = self.log_alpha.exp()
        return alpha.unsqueeze(-1) if self._in_target else alpha

    def _compute_target_v2(self, tensordict):
        self._in_target = True
        try:
            return super()._compute_target_v2(tensordict)
        finally:
            self._in_target = False


def tanh_normal_actor_and_q(cfg: DictConfig, env: EnvBase, spec, seeds: list[int] | None):
    """The tanh-Normal actor and the two Q-networks: actor first, then the Q-networks, each member's
    from its own seed."""
    obs, act, keys = observation_size(env), spec.shape[-1], env_keys(env)

    def networks():
        q = [state_action_value_network(obs, act, cfg.critic.num_cells, [keys.observation, keys.action])
             for _ in range(2)]
        return nn.ModuleDict({"actor": mlp(obs, 2 * act, list(cfg.actor.num_cells)), "q": nn.ModuleList(q)})

    nets = build_members(networks, seeds)
    # TorchRL's sota SAC: loc and a scale through softplus biased to 1 at 0, floored at scale_lb.
    extractor = NormalParamExtractor(scale_mapping="biased_softplus_1.0", scale_lb=cfg.actor.min_scale)
    actor = ProbabilisticActor(
        TensorDictSequential(TensorDictModule(nets["actor"], [keys.observation], ["params"]),
                             TensorDictModule(extractor, ["params"], ["loc", "scale"])),
        in_keys=["loc", "scale"], out_keys=[keys.action], spec=spec, distribution_class=TanhNormal,
        distribution_kwargs={"low": spec.space.low, "high": spec.space.high, "tanh_loc": False})
    return actor, list(nets["q"])


def make_agent(cfg: DictConfig, env: EnvBase, iterations: int, seeds: list[int] | None = None,
               device: str = "cpu") -> Agent:
    """`iterations`: the trainer's, each `frames_per_batch` env steps and `updates_per_batch`
    gradient steps. `seeds`: one per member (rlpipe/members.py); None: one agent from the global RNG."""
    spec = continuous_action_spec(env)
    members = 1 if seeds is None else len(seeds)
    actor, q_networks = tanh_normal_actor_and_q(cfg, env, spec, seeds)

    kwargs = dict(loss_function=cfg.loss_function, alpha_init=cfg.alpha_init, fixed_alpha=not cfg.learn_alpha,
                  target_entropy=cfg.target_entropy, num_qvalue_nets=2, action_spec=spec, delay_qvalue=True,
                  reduction="none", scalar_output_mode="exclude")
    # Unreduced: the trainer takes each member's mean (rlpipe.members.member_loss).
    loss = (SACLoss(actor, q_networks, **kwargs) if members == 1 else
            MemberSACLoss(actor, q_networks, members=members, **kwargs))
    loss.make_value_estimator(ValueEstimators.TD0, gamma=cfg.gamma)
    target_updater = SoftUpdate(loss, tau=cfg.tau)
    loss.to(device)
    # One Adam, three parameter groups: Adam is per parameter, and each loss term's gradient reaches
    # only its own networks (SACLoss detaches the Q-networks in the actor loss and the log-probs in
    # the temperature's), so this is the recipe's three optimizers.
    groups = [{"params": list(loss.actor_network_params.values(True, True)), "lr": cfg.actor.lr},
              {"params": list(loss.qvalue_network_params.values(True, True)), "lr": cfg.critic.lr}]
    if cfg.learn_alpha:
        groups.append({"params": [loss.log_alpha], "lr": cfg.alpha_lr})
    optimizer, schedules = adam_with_decay(groups, cfg.lr_end_factor, iterations * cfg.updates_per_batch)
    replay_buffer = transition_replay_buffer(cfg.buffer_size, cfg.batch_size, cfg.updates_per_batch, members,
                                             device, env, n_steps=cfg.n_steps, gamma=cfg.gamma)
    def member_minibatches(batch):
        # One draw of every update's rows, each minibatch [K, M]: the members' temperatures broadcast
        # over it (MemberSACLoss).
        return replay_buffer.sample().reshape(members, cfg.updates_per_batch, -1).unbind(1)

    collect_policy, env_transforms = actor, None
    if cfg.ou_noise.enabled:
        # Temporally correlated exploration (SB3/Zoo's TD3 `noise_type: ornstein-uhlenbeck`, the same
        # theta/dt/sigma update) added to the sampled action, reset where InitTracker marks an episode
        # start; its state rides in the collector's tensordict (so checkpoints carry it), one row per
        # env copy, so members draw disjoint noise. A stand-in for gSDE: TorchRL's gSDEModule keeps one
        # sigma for all members and would have to feed the loss's distribution.
        x = cfg.ou_noise
        ou = OrnsteinUhlenbeckProcessModule(spec, eps_init=1.0, eps_end=1.0, annealing_num_steps=1,
                                            theta=x.theta, sigma=x.sigma, dt=x.dt, device=device)
        collect_policy, env_transforms = TensorDictSequential(actor, ou), lambda: [InitTracker()]

    return Agent(
        policy=actor, collect_policy=collect_policy, loss=loss, optimizer=optimizer, env_transforms=env_transforms,
        frames_per_batch=cfg.frames_per_batch * members, updates_per_batch=cfg.updates_per_batch, members=members,
        replay_buffer=replay_buffer, init_random_frames=cfg.init_random_frames * members,
        target_updater=target_updater, schedules=schedules, max_grad_norm=cfg.max_grad_norm,
        postproc=transition_postproc(cfg.n_steps, env),
        # The two Q-networks' parameters (and their targets') are stacked [2, K, ...] by SACLoss.
        member_dim=lambda name: 1 if "qvalue_network_params" in name else 0,
        metrics=lambda: {"alpha": loss.log_alpha.detach().exp().reshape(-1).tolist()},  # each member's
        minibatches=member_minibatches if members > 1 else None,  # None: the Agent's replay draws
    )


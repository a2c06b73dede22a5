"""TD3 (Fujimoto et al. 2018): a deterministic tanh actor with Gaussian exploration noise, clipped
double Q-learning, target-policy smoothing, and actor and target updates delayed to every
`policy_delay`-th critic step, trained by TorchRL's `TD3Loss` over a FIFO replay buffer after a
uniform random warm-up. Configured by rlpipe/schema.py's `TD3Config` (SB3's TD3 defaults).
"""

from __future__ import annotations

import torch
from omegaconf import DictConfig
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModule, TensorDictSequential
from torch import nn
from torchrl.envs import EnvBase
from torchrl.modules import AdditiveGaussianModule, TanhModule
from torchrl.objectives import SoftUpdate, TD3Loss, ValueEstimators

from rlpipe.agent import Agent
from rlpipe.envs import continuous_action_spec, env_keys, observation_size
from rlpipe.members import build_members
from rlpipe.networks import mlp, state_action_value_network
from rlpipe.replay import transition_postproc, transition_replay_buffer
from rlpipe.schedules import adam_with_decay


class ScaledNoiseTD3Loss(TD3Loss):
    """`TD3Loss` with its target-smoothing noise in units of each action's half range, as SB3 (which
    acts in [-1, 1]) and CleanRL (`* action_scale`) have it. TorchRL adds `randn * policy_noise`,
    clipped to `noise_clip`, in the action's own units: Humanoid's +-0.4 torques would get a std of
    half their range. Both become per-action buffers, which `TD3Loss.value_loss`'s `randn_like(act) *
    policy_noise` and `clamp(-noise_clip, noise_clip)` broadcast."""

    def __init__(self, actor, qvalue_networks: list, *, policy_noise: float, noise_clip: float, **kwargs):
        super().__init__(actor, qvalue_networks, **kwargs)
        if len(qvalue_networks) == 1:
            # DDPG's one critic: TorchRL stacks a one-module list with `expand_identical=True`, which
            # gives expanded views, not parameters (Adam: "can't optimize a non-leaf Tensor").
            self.qvalue_network_params = TensorDict.from_modules(*qvalue_networks, as_module=True)
        half_range = (self.max_action - self.min_action) / 2
        del self.policy_noise, self.noise_clip  # plain floats in TD3Loss: buffers here
        self.register_buffer("policy_noise", policy_noise * half_range)
        self.register_buffer("noise_clip", noise_clip * half_range)

    def actor_loss(self, tensordict: TensorDictBase) -> tuple[torch.Tensor, dict]:
        """-Q1(s, pi(s)), the first Q-network's alone (Fujimoto et al.'s, SB3's and CleanRL's actor
        loss). `TD3Loss.actor_loss` computes every Q-network on the actor's actions (vmapped) and keeps
        the first: the second's forward and backward were wasted, and the vmapped Q-networks' `bmm`
        was a large part of the update's CPU time."""
        weights = self._maybe_get_priority_weight(tensordict)
        acting = tensordict.select(*self.actor_network.in_keys, strict=False)
        with self.actor_network_params.to_module(self.actor_network, preserve_module_state=False):
            acting = self.actor_network(acting)
        with self._cached_detach_qvalue_network_params[0].to_module(self.qvalue_network, preserve_module_state=False):
            q1 = self.qvalue_network(acting.select(*self.qvalue_network.in_keys, strict=False))
        q1 = q1.get(self.tensor_keys.state_action_value).squeeze(-1)
        return self._reduce_loss(-q1, tensordict=tensordict, weights=weights), {"state_action_value_actor": q1.detach()}

    def critic_loss(self, tensordict: TensorDictBase) -> TensorDictBase:
        """The steps between the actor's: the Q-networks' term alone (its TD errors as priorities)."""
        loss_qvalue, metadata = self.value_loss(tensordict)
        tensordict.set(self.tensor_keys.priority, metadata["td_error"].detach().max(0)[0])
        return TensorDict(loss_qvalue=loss_qvalue)


def make_agent(cfg: DictConfig, env: EnvBase, iterations: int, seeds: list[int] | None = None,
               device: str = "cpu") -> Agent:
    """`iterations`: the trainer's, each `frames_per_batch` env steps and `updates_per_batch`
    gradient steps. `seeds`: one per member (rlpipe/members.py); None: one agent from the global RNG."""
    spec = continuous_action_spec(env)
    members = 1 if seeds is None else len(seeds)
    obs, act, keys = observation_size(env), spec.shape[-1], env_keys(env)

    def networks():  # actor, then the Q-networks: each member's from its own seed
        q = [state_action_value_network(obs, act, cfg.critic.num_cells, [keys.observation, keys.action])
             for _ in range(cfg.num_qvalue_nets)]
        return nn.ModuleDict({"actor": mlp(obs, act, list(cfg.actor.num_cells)), "q": nn.ModuleList(q)})

    nets = build_members(networks, seeds)
    # tanh onto the action box: low + (high - low) (tanh(x) + 1) / 2, SB3's squashed output.
    actor = TensorDictSequential(TensorDictModule(nets["actor"], [keys.observation], ["action_preactivation"]),
                                 TanhModule(["action_preactivation"], [keys.action], spec=spec))
    half_range = (spec.space.high - spec.space.low) / 2
    # Each collected action gets its own draw: every member's rows draw apart from the others'.
    exploration = AdditiveGaussianModule(spec, sigma_init=1.0, sigma_end=1.0, annealing_num_steps=1, mean=0.0,
                                         std=(cfg.exploration_noise * half_range).tolist(), device=device,
                                         action_key=keys.action)
    collect_policy = TensorDictSequential(actor, exploration)

    loss = ScaledNoiseTD3Loss(actor, list(nets["q"]), action_spec=spec, num_qvalue_nets=cfg.num_qvalue_nets,
                              policy_noise=cfg.target_policy_noise, noise_clip=cfg.target_noise_clip,
                              loss_function=cfg.loss_function, delay_actor=True, delay_qvalue=True,
                              reduction="none")  # unreduced: the trainer takes each member's mean
    loss.make_value_estimator(ValueEstimators.TD0, gamma=cfg.gamma)
    target_updater = SoftUpdate(loss, tau=cfg.tau)
    loss.to(device)
    # One Adam, two parameter groups: the actor's term reaches only the actor (TD3Loss detaches the
    # Q-networks in it), the critic's only the Q-networks: the recipe's two optimizers.
    optimizer, schedules = adam_with_decay(
        [{"params": list(loss.actor_network_params.values(True, True)), "lr": cfg.actor.lr},
         {"params": list(loss.qvalue_network_params.values(True, True)), "lr": cfg.critic.lr}],
        cfg.lr_end_factor, iterations * cfg.updates_per_batch)
    replay_buffer = transition_replay_buffer(cfg.buffer_size, cfg.batch_size, cfg.updates_per_batch, members,
                                             device, env, n_steps=cfg.n_steps, gamma=cfg.gamma)
    return Agent(
        policy=actor, collect_policy=collect_policy, loss=loss, optimizer=optimizer,
        frames_per_batch=cfg.frames_per_batch * members, updates_per_batch=cfg.updates_per_batch, members=members,
        replay_buffer=replay_buffer, init_random_frames=cfg.init_random_frames * members,
        target_updater=target_updater, schedules=schedules, max_grad_norm=cfg.max_grad_norm,
        postproc=transition_postproc(cfg.n_steps, env), policy_delay=cfg.policy_delay, critic_loss=loss.critic_loss,
        # The Q-networks' parameters (and their targets') are stacked [num_qvalue_nets, K, ...] by TD3Loss.
        member_dim=lambda name: 1 if "qvalue_network_params" in name else 0,
    )

"""What an algorithm module hands the generic trainer.

An algorithm (`rlpipe.algos.<name>.make_agent`) builds these parts from its config; the trainer
only ever calls them. Off-policy algorithms bring a replay buffer and a target updater; on-policy
ones leave both `None` and train on each fresh batch. What each iteration's gradient steps train on
is the algorithm's too (`minibatches`): by default `updates_per_batch` replay draws, or the fresh
batch that many times; PPO brings epochs of shuffled minibatches.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.data import ReplayBuffer
from torchrl.envs import Transform
from torchrl.objectives import LossModule, TargetNetUpdater

from rlpipe.envs.keys import EnvKeys
from rlpipe.members import split_member_draw


@dataclass
class Agent:
    policy: TensorDictModuleBase  # deterministic: evaluation and deployment
    collect_policy: TensorDictModuleBase  # what the collector acts with (exploration included)
    loss: LossModule  # holds the networks (and target networks) being trained
    optimizer: torch.optim.Optimizer
    frames_per_batch: int  # frames the collector gathers per trainer iteration
    updates_per_batch: int = 1  # gradient steps per iteration
    replay_buffer: ReplayBuffer | None = None
    init_random_frames: int = 0  # frames from a uniform random policy before training starts
    target_updater: TargetNetUpdater | None = None
    schedules: list[Any] = field(default_factory=list)  # `.step()` once per gradient step
    max_grad_norm: float | None = None
    # Algorithm-specific values to log: one for every member (DQN's epsilon) or a list, each member's own.
    metrics: Callable[[], dict[str, float | list[float]]] = dict
    postproc: Callable | None = None  # applied by the collector to each batch (e.g. keep what replay needs)
    # Fresh transforms that every env the policy acts in needs (e.g. a recurrent state's primer);
    # a factory, because worker processes build their own envs. The observation normalisation goes
    # before them (rlpipe.observation_stats.policy_transforms composes both from this agent's fields).
    env_transforms: Callable[[], list[Transform]] | None = None
    compilable: bool = True  # False where torch.compile would recompile the update on every batch
    # False: the compiled update and advantage skip Dynamo's guards on modules (rlpipe/update.py
    # compile_step), for agents whose modules change nothing but tensors between calls (PPO).
    module_guards: bool = True
    # Independent agents trained together (rlpipe/members.py): every batch, and every network's
    # parameters, lead with them member-major; frames_per_batch and init_random_frames count all.
    members: int = 1
    # Where a loss parameter's member dim is (its name -> dim): first, unless e.g. an ensemble dim leads.
    member_dim: Callable[[str], int] = lambda name: 0
    # The collected batch -> the same with advantages and value targets, once per batch before its
    # gradient steps (PPO's GAE over the whole batch); compiled with the loss (rlpipe/update.py).
    advantage: Callable[[TensorDictBase], TensorDictBase] | None = None
    # The collected batch -> what each of this iteration's gradient steps trains on (None: the default).
    minibatches: Callable[[TensorDictBase], Iterable[TensorDictBase]] | None = None
    # TD3's delayed policy updates (rlpipe/update.py make_update): every `policy_delay`-th gradient
    # step trains `loss` whole and steps the target networks; the others train `critic_loss` (the
    # loss module's value terms alone).
    policy_delay: int = 1
    critic_loss: Callable[[TensorDictBase], TensorDictBase] | None = None
    # Gradient steps taken, and each loss term's latest value (with a policy delay): checkpointed.
    gradient_steps: int = 0
    loss_terms: dict[str, torch.Tensor] = field(default_factory=dict)
    # After each gradient step, its minibatch (with what the loss wrote into it, e.g. TD errors):
    # prioritized replay's new priorities.
    after_update: Callable[[TensorDictBase], None] | None = None
    # What reads episode ends (`done`, `terminated`): a loss, or a value estimator the algorithm runs
    # itself (PPO's GAE); empty: the loss. A training env with end-of-life signals (Atari) points
    # them at its end-of-life keys (rlpipe.atari.EndOfLife.register_keys).
    episode_end_readers: list[Any] = field(default_factory=list)
    # Set by the trainer (rlpipe/observation_stats.py): each member's frozen observation statistics,
    # {"loc", "scale"} [K, D], which `env_transforms` then normalises by; None without.
    observation_stats: dict[str, torch.Tensor] | None = None
    # Set by the trainer (rlpipe/running_norm.py, `env.running_norm`): each member's running
    # observation and return statistics, which the training env updates; None without.
    running_norm: Any = None
    # Set by rlpipe.algos.make_agent: the keys of the env the agent was built for, which the envs
    # it acts in (their normalisers) and evaluation read.
    keys: EnvKeys | None = None

    def __post_init__(self):
        if self.policy_delay > 1 and self.critic_loss is None:
            raise ValueError("a policy delay needs the critic's loss for the steps between the actor's")
        if self.minibatches is None:
            self.minibatches = self._replay_draws if self.replay_buffer is not None else self._fresh_batch

    def _replay_draws(self, batch: TensorDictBase) -> tuple[TensorDictBase, ...]:
        # One draw holds every update's minibatch: the buffer does not change between them, and each
        # draw pays the replay buffer's per-call overhead once.
        return split_member_draw(self.replay_buffer.sample(), self.members, self.updates_per_batch)

    def _fresh_batch(self, batch: TensorDictBase) -> list[TensorDictBase]:
        return [batch] * self.updates_per_batch

    def member_networks(self, k: int) -> dict[str, torch.Tensor]:
        """Member k's trained networks, every parameter the loss trains (policy, critics, Q-networks),
        as the same recipe trained alone holds them (up to unit dims): what a shipped agent carries so
        that `init_from` can transfer its critic too (copies on the CPU)."""
        return {name: (p if self.members == 1 else p.select(self.member_dim(name), k)).detach().cpu().clone()
                for name, p in self.loss.named_parameters()}

    def load_member_networks(self, k: int, state: dict[str, torch.Tensor]) -> None:
        """Writes `member_networks`' form into member k (a ValueError names what does not fit)."""
        params = dict(self.loss.named_parameters())
        if state.keys() != params.keys():
            raise ValueError(f"other networks than this run's ({sorted(state.keys() ^ params.keys())[:3]} in one only)")
        with torch.no_grad():
            for name, p in params.items():
                dest = p if self.members == 1 else p.select(self.member_dim(name), k)
                # up to unit dims: a member's own SAC temperature is [1], a solo run's a scalar
                if dest.squeeze().shape != state[name].squeeze().shape:
                    raise ValueError(f"{name} is {list(state[name].shape)} there, {list(dest.shape)} here")
                dest.copy_(state[name].reshape(dest.shape))

    def state_dict(self) -> dict[str, Any]:
        """Everything training changes: networks (target networks included), exploration counters,
        optimizer, schedules, the replay buffer's contents and write position, the target updater's
        step count (TorchRL's `HardUpdate` keeps it as a plain attribute, outside any state dict), the
        gradient steps taken and the latest loss terms (a policy delay's place in its cycle)."""
        return {
            "loss": self.loss.state_dict(),
            "collect_policy": self.collect_policy.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "schedules": [s.state_dict() for s in self.schedules],
            "replay_buffer": self.replay_buffer.state_dict() if self.replay_buffer is not None else None,
            "target_updater_counter": getattr(self.target_updater, "counter", None),
            "observation_stats": self.observation_stats,  # frozen: restored by the trainer (resume)
            "running_norm": self.running_norm.state_dict() if self.running_norm is not None else None,  # likewise
            "gradient_steps": self.gradient_steps,
            "loss_terms": dict(self.loss_terms),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.loss.load_state_dict(state["loss"])
        self.collect_policy.load_state_dict(state["collect_policy"])
        self.optimizer.load_state_dict(state["optimizer"])
        for schedule, schedule_state in zip(self.schedules, state["schedules"], strict=True):
            schedule.load_state_dict(schedule_state)
        if self.replay_buffer is not None and state.get("replay_buffer") is not None:
            self.replay_buffer.load_state_dict(state["replay_buffer"])
        if state.get("target_updater_counter") is not None:
            self.target_updater.counter = state["target_updater_counter"]
        self.gradient_steps = state.get("gradient_steps", 0)  # checkpoints before policy delays: no cycle
        self.loss_terms = dict(state.get("loss_terms", {}))

"""A2C: a stochastic actor and a state-value critic trained on each fresh batch with TorchRL's
`A2CLoss`; returns and advantages come from its GAE value estimator (lambda=1: discounted returns
over the segment, bootstrapped with the critic unless terminal). Configured by `conf/algo/a2c.yaml`."""

from __future__ import annotations

from functools import partial

import torch
from omegaconf import DictConfig
from tensordict.nn import TensorDictModule, TensorDictModuleBase, TensorDictSequential
from torch import nn
from torch.distributions import Categorical
from torch.nn import functional as F
from torchrl.envs import EnvBase, InitTracker
from torchrl.modules import (
    GRUModule,
    IndependentNormal,
    LSTMModule,
    OneHotCategorical,
    ProbabilisticActor,
    ValueOperator,
    set_recurrent_mode,
)
from torchrl.objectives import A2CLoss, ValueEstimators

from rlpipe.agent import Agent, ConfigError
from rlpipe.envs import is_discrete, observation_size
from rlpipe.members import StackedLinear, build_members
from rlpipe.networks import mlp, trunk


class GaussianHeads(nn.Module):
    """The report's action heads: a tanh mean and a softplus scale, one Normal per action dimension.
    `min_scale` keeps the density finite where softplus underflows."""

    def __init__(self, in_features: int, action_dim: int, min_scale: float):
        super().__init__()
        self.loc = nn.Linear(in_features, action_dim)
        self.scale = nn.Linear(in_features, action_dim)
        self.min_scale = min_scale

    def forward(self, features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return torch.tanh(self.loc(features)), F.softplus(self.scale(features)) + self.min_scale


RECURRENT = {"lstm": LSTMModule, "gru": GRUModule}


def make_body(cfg: DictConfig, obs: int) -> TensorDictModuleBase:
    """observation -> features. `mlp`: ReLU layers of widths `num_cells`. `lstm`/`gru`: the first
    hidden layer becomes a recurrent cell of that width (its state is carried by the env tensordict
    and reset at episode starts), followed by the remaining ReLU layers."""
    if cfg.network == "mlp":
        return TensorDictModule(trunk(obs, list(cfg.num_cells)), ["observation"], ["features"])
    cell = RECURRENT[cfg.network](input_size=obs, hidden_size=cfg.num_cells[0], in_key="observation",
                                  out_key="recurrent_features")
    rest = TensorDictModule(trunk(cfg.num_cells[0], list(cfg.num_cells[1:])), ["recurrent_features"], ["features"])
    return TensorDictSequential(cell, rest)


def make_actor(cfg: DictConfig, env: EnvBase) -> ProbabilisticActor:
    spec = env.full_action_spec_unbatched["action"]
    fits = "categorical" if is_discrete(spec) else "normal"
    if cfg.distribution not in ("auto", fits):
        raise ConfigError(f"algo.actor.distribution={cfg.distribution} does not fit this env's "
                          f"{'discrete' if fits == 'categorical' else 'continuous'} actions: use {fits} or auto")
    if cfg.network not in ("mlp", *RECURRENT):
        raise ConfigError(f"algo.actor.network={cfg.network!r} is not one of mlp, lstm, gru")
    body = make_body(cfg, observation_size(env))
    width = cfg.num_cells[-1]
    if fits == "categorical":
        head = TensorDictModule(nn.Linear(width, int(spec.n)), ["features"], ["logits"])
        one_hot = spec.__class__.__name__.startswith("OneHot")
        return ProbabilisticActor(TensorDictSequential(body, head), in_keys=["logits"], spec=spec, return_log_prob=True,
                                  distribution_class=OneHotCategorical if one_hot else Categorical)
    head = TensorDictModule(GaussianHeads(width, spec.shape[-1], cfg.min_scale), ["features"], ["loc", "scale"])
    return ProbabilisticActor(TensorDictSequential(body, head), in_keys=["loc", "scale"], spec=spec,
                              distribution_class=IndependentNormal, return_log_prob=True)


class SegmentA2CLoss(A2CLoss):
    """`A2CLoss` for recurrent actors: each [..., T] segment is re-run through the cell from the state
    stored at its first step, resetting where `is_init` marks an episode start (TorchRL's recurrent
    mode), so the log-probabilities are those the collector sampled with."""

    def forward(self, tensordict):
        with set_recurrent_mode(True):
            return super().forward(tensordict)


def bootstrap_from_last_state(batch):
    """The report's code bootstraps each segment with V(s_{T-1}), the last state acted in, where the
    return needs V(s_T), the state after the last step: replays that off-by-one for its experiment.
    A new entry, not an in-place write: the collector reuses its buffers for the next segment."""
    last_state = batch["next", "observation"].clone()
    last_state[..., -1, :] = batch["observation"][..., -1, :]
    out = batch.exclude(("next", "observation"))
    out.set(("next", "observation"), last_state)
    return out


def first_layer_l2(module: nn.Module, l2: float) -> list[dict]:
    """Parameter groups giving Keras' `kernel_regularizer=l2(l2)` on the first Linear's weight:
    Adam's (coupled) weight_decay adds wd * w to the gradient, the gradient of (wd / 2) * ||w||^2."""
    params = [p for p in module.parameters() if p.requires_grad]
    if l2 == 0:
        return [{"params": params}]
    first = next(m for m in module.modules() if isinstance(m, nn.Linear | StackedLinear | nn.LSTM | nn.GRU))
    decayed = [first.weight] if isinstance(first, nn.Linear | StackedLinear) else [first.weight_ih_l0]
    rest = [p for p in params if all(p is not d for d in decayed)]
    return [{"params": decayed, "weight_decay": 2 * l2}, {"params": rest}]


def make_agent(cfg: DictConfig, env: EnvBase, total_updates: int, seeds: list[int] | None = None,
               device: str = "cpu") -> Agent:
    """`seeds`: one per member (rlpipe/members.py); None: one agent from the global RNG. `env` is
    one member's training env. Networks are initialised on the CPU, then moved to `device`."""
    recurrent = cfg.actor.network in RECURRENT
    members = 1 if seeds is None else len(seeds)
    if recurrent and members > 1:
        raise ConfigError(f"algo.actor.network={cfg.actor.network} trains one seed per process for now: "
                          f"num_seeds={members} needs algo.actor.network=mlp")

    def networks():  # actor first, then critic: the order a one-seed run has always drawn them in
        return nn.ModuleDict({"actor": make_actor(cfg.actor, env),
                              "critic": mlp(observation_size(env), 1, list(cfg.critic.num_cells))})

    nets = build_members(networks, seeds)
    actor, critic = nets["actor"], ValueOperator(nets["critic"], in_keys=["observation"])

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
    optimizer = torch.optim.Adam(groups, fused=True)  # one kernel over all parameters: ~3x faster step
    schedules = []
    if cfg.lr_end_factor != 1.0:
        schedules.append(torch.optim.lr_scheduler.LinearLR(optimizer, 1.0, cfg.lr_end_factor, total_updates))
    return Agent(
        policy=actor, collect_policy=actor, loss=loss, optimizer=optimizer,
        frames_per_batch=cfg.num_steps * env.batch_size.numel() * members, schedules=schedules, members=members,
        max_grad_norm=cfg.max_grad_norm,
        # Recurrent actors need every env they act in to mark episode starts and hold their state.
        env_transforms=partial(recurrent_env_transforms, actor) if recurrent else None,
        compilable=not recurrent,  # measured: recurrent mode recompiles per batch, ~1 update/s
        postproc=bootstrap_from_last_state if cfg.bootstrap == "last_state" else None,
    )


def recurrent_env_transforms(actor: ProbabilisticActor) -> list:
    cell = next(m for m in actor.modules() if isinstance(m, tuple(RECURRENT.values())))
    return [InitTracker(), cell.make_tensordict_primer()]

"""A2C: a stochastic actor and a state-value critic trained on each fresh batch with TorchRL's
`A2CLoss`; returns and advantages come from its GAE value estimator (lambda=1: discounted returns
over the segment, bootstrapped with the critic unless terminal). Configured by `conf/algo/a2c.yaml`."""

from __future__ import annotations

import torch
from omegaconf import DictConfig
from tensordict.nn import TensorDictModule
from torch import nn
from torch.distributions import Categorical
from torch.nn import functional as F
from torchrl.envs import EnvBase
from torchrl.modules import IndependentNormal, OneHotCategorical, ProbabilisticActor, ValueOperator
from torchrl.objectives import A2CLoss, ValueEstimators

from rlpipe.agent import Agent, ConfigError
from rlpipe.envs import is_discrete, observation_size
from rlpipe.networks import mlp, trunk


class GaussianHeads(nn.Module):
    """The report's actor: a ReLU trunk, a tanh mean head and a softplus scale head, one Normal per
    action dimension. `min_scale` keeps the density finite where softplus underflows."""

    def __init__(self, in_features: int, action_dim: int, num_cells: list[int], min_scale: float):
        super().__init__()
        self.trunk = trunk(in_features, num_cells)
        self.loc = nn.Linear(num_cells[-1], action_dim)
        self.scale = nn.Linear(num_cells[-1], action_dim)
        self.min_scale = min_scale

    def forward(self, observation: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        h = self.trunk(observation)
        return torch.tanh(self.loc(h)), F.softplus(self.scale(h)) + self.min_scale


def make_actor(cfg: DictConfig, env: EnvBase) -> ProbabilisticActor:
    spec = env.full_action_spec_unbatched["action"]
    obs = observation_size(env)
    fits = "categorical" if is_discrete(spec) else "normal"
    if cfg.distribution not in ("auto", fits):
        raise ConfigError(f"algo.actor.distribution={cfg.distribution} does not fit this env's "
                          f"{'discrete' if fits == 'categorical' else 'continuous'} actions: use {fits} or auto")
    if fits == "categorical":
        logits = TensorDictModule(mlp(obs, int(spec.n), list(cfg.num_cells)), ["observation"], ["logits"])
        one_hot = spec.__class__.__name__.startswith("OneHot")
        return ProbabilisticActor(logits, in_keys=["logits"], spec=spec, return_log_prob=True,
                                  distribution_class=OneHotCategorical if one_hot else Categorical)
    heads = GaussianHeads(obs, spec.shape[-1], list(cfg.num_cells), cfg.min_scale)
    return ProbabilisticActor(TensorDictModule(heads, ["observation"], ["loc", "scale"]), in_keys=["loc", "scale"],
                              spec=spec, distribution_class=IndependentNormal, return_log_prob=True)


def make_agent(cfg: DictConfig, env: EnvBase, total_updates: int) -> Agent:
    actor = make_actor(cfg.actor, env)
    critic = ValueOperator(mlp(observation_size(env), 1, list(cfg.critic.num_cells)), in_keys=["observation"])

    loss = A2CLoss(actor, critic, entropy_coeff=cfg.entropy_coef, critic_coeff=cfg.critic_coef,
                   loss_critic_type=cfg.loss_critic_type)
    loss.make_value_estimator(ValueEstimators.GAE, gamma=cfg.gamma, lmbda=cfg.gae_lambda)
    # One Adam over two parameter groups is two independent Adams: the update is per parameter.
    optimizer = torch.optim.Adam([{"params": actor.parameters(), "lr": cfg.actor.lr},
                                  {"params": critic.parameters(), "lr": cfg.critic.lr}])
    schedules = []
    if cfg.lr_end_factor != 1.0:
        schedules.append(torch.optim.lr_scheduler.LinearLR(optimizer, 1.0, cfg.lr_end_factor, total_updates))
    return Agent(
        policy=actor, collect_policy=actor, loss=loss, optimizer=optimizer,
        frames_per_batch=cfg.num_steps * env.batch_size.numel(), schedules=schedules,
        max_grad_norm=cfg.max_grad_norm,
    )

"""Policy and value networks the actor-critic algorithms share (A2C, PPO): the report's Gaussian
actor (tanh mean, softplus scale) or a categorical one, an MLP or recurrent body, an MLP critic,
and Keras-style l2 on a first layer."""

from __future__ import annotations

import torch
from omegaconf import DictConfig
from tensordict.nn import TensorDictModule, TensorDictModuleBase, TensorDictSequential
from tensordict.utils import NestedKey
from torch import nn
from torch.distributions import Categorical
from torch.nn import functional as F
from torchrl.envs import EnvBase, InitTracker
from torchrl.modules import (
    ActorValueOperator,
    GRUModule,
    IndependentNormal,
    LSTMModule,
    OneHotCategorical,
    ProbabilisticActor,
    ValueOperator,
)
from torchrl.modules.utils import get_primers_from_module

from rlpipe.envs import env_keys, is_discrete, observation_size
from rlpipe.errors import ConfigError
from rlpipe.members import build_members
from rlpipe.networks import ACTIVATIONS, ENCODERS, mlp, trunk
from rlpipe.stacked import StackedLinear, StackedRNNParameters


class GaussianHeads(nn.Module):
    """The report's action heads: a tanh mean and a softplus scale, one Normal per action dimension.
    The tanh is mapped onto the action bounds (the report's LunarLander has [-1, 1], where this is
    the identity; Pendulum's torque is [-2, 2], which a bare tanh mean could only half reach).
    `min_scale` keeps the density finite where softplus underflows. `scale="parameter"`: SB3's
    state-independent scale instead, exp of a learned log-scale per action dimension (starting at
    `log_scale_init`, SB3's log_std_init: 0, a scale of 1)."""

    def __init__(self, in_features: int, action_dim: int, min_scale: float, low=None, high=None,
                 scale: str = "state", log_scale_init: float = 0.0):
        super().__init__()
        self.loc = nn.Linear(in_features, action_dim)
        self.state_scale = scale == "state"
        if self.state_scale:
            self.scale = nn.Linear(in_features, action_dim)
        else:
            self.log_scale = nn.Parameter(torch.full((action_dim,), float(log_scale_init)))
        self.min_scale = min_scale
        low = -torch.ones(action_dim) if low is None else torch.as_tensor(low, dtype=torch.float32)
        high = torch.ones(action_dim) if high is None else torch.as_tensor(high, dtype=torch.float32)
        # Not persistent: saved agents without it in their state (all with [-1, 1] bounds) load.
        self.register_buffer("loc_half_range", (high - low) / 2, persistent=False)
        self.register_buffer("loc_middle", (high + low) / 2, persistent=False)

    @classmethod
    def stack_members(cls, heads: list[GaussianHeads]) -> GaussianHeads:
        """The K members' heads as one (rlpipe/members.py): stacked Linears, and the log-scales
        stacked [K, A] and named as member parameters, so `member_state_dict` slices them."""
        from rlpipe.stacked import StackedLinear

        first = heads[0]
        first.loc = StackedLinear([h.loc for h in heads])
        if first.state_scale:
            first.scale = StackedLinear([h.scale for h in heads])
        else:
            first.log_scale = nn.Parameter(torch.stack([h.log_scale.detach() for h in heads]))
            first.member_parameters = ("log_scale",)
        return first

    def forward(self, features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        loc = self.loc_middle + self.loc_half_range * torch.tanh(self.loc(features))
        if self.state_scale:
            return loc, F.softplus(self.scale(features)) + self.min_scale
        scale = self.log_scale.exp()
        if scale.dim() == 2:  # stacked [K, A]: member k's rows of the member-major batch get its own
            rows = loc.numel() // loc.shape[-1]
            return loc, scale.repeat_interleave(rows // scale.shape[0], dim=0).reshape(loc.shape)
        return loc, scale.expand_as(loc)


RECURRENT = {"lstm": LSTMModule, "gru": GRUModule}


def make_body(cfg: DictConfig, obs: int, in_key: NestedKey) -> TensorDictModuleBase:
    """`in_key` (the observation, or a shared encoder's `hidden`) -> features. `mlp`: layers of
    widths `num_cells` (`activation`: relu, the report's, or tanh, SB3's default for PPO). `lstm`/`gru`:
    the first hidden layer becomes a recurrent cell of that width (its state is carried by the env
    tensordict and reset at episode starts), followed by the remaining layers."""
    activation = ACTIVATIONS[cfg.get("activation", "relu")]
    if cfg.network == "mlp":
        return TensorDictModule(trunk(obs, list(cfg.num_cells), activation), [in_key], ["features"])
    cell = RECURRENT[cfg.network](input_size=obs, hidden_size=cfg.num_cells[0], in_key=in_key,
                                  out_key="recurrent_features")
    rest = TensorDictModule(trunk(cfg.num_cells[0], list(cfg.num_cells[1:]), activation), ["recurrent_features"],
                            ["features"])
    return TensorDictSequential(cell, rest)


def make_actor(cfg: DictConfig, env: EnvBase, in_features: int | None = None,
               in_key: NestedKey | None = None) -> ProbabilisticActor:
    """`in_features`, `in_key`: what the body reads (default: the env's observation)."""
    spec = env.full_action_spec_unbatched[env.action_key]
    in_key = env_keys(env).observation if in_key is None else in_key
    fits = "categorical" if is_discrete(spec) else "normal"
    if cfg.distribution not in ("auto", fits):
        raise ConfigError(f"algo.actor.distribution={cfg.distribution} does not fit this env's "
                          f"{'discrete' if fits == 'categorical' else 'continuous'} actions: use {fits} or auto")
    if cfg.network not in ("mlp", *RECURRENT):
        raise ConfigError(f"algo.actor.network={cfg.network!r} is not one of mlp, lstm, gru")
    in_features = observation_size(env) if in_features is None else in_features
    body = make_body(cfg, in_features, in_key)
    width = cfg.num_cells[-1] if len(cfg.num_cells) else in_features
    if fits == "categorical":
        head = TensorDictModule(nn.Linear(width, int(spec.n)), ["features"], ["logits"])
        one_hot = spec.__class__.__name__.startswith("OneHot")
        return ProbabilisticActor(TensorDictSequential(body, head), in_keys=["logits"], out_keys=[env.action_key],
                                  spec=spec, return_log_prob=True,
                                  distribution_class=OneHotCategorical if one_hot else Categorical)
    heads = GaussianHeads(width, spec.shape[-1], cfg.min_scale, spec.space.low, spec.space.high,
                          cfg.get("scale", "state"), cfg.get("log_scale_init", 0.0))
    head = TensorDictModule(heads, ["features"], ["loc", "scale"])
    return ProbabilisticActor(TensorDictSequential(body, head), in_keys=["loc", "scale"], out_keys=[env.action_key],
                              spec=spec, distribution_class=IndependentNormal, return_log_prob=True)


def actor_critic(cfg: DictConfig, env: EnvBase, seeds: list[int] | None) -> tuple[ProbabilisticActor, ValueOperator]:
    """`cfg.actor`'s policy and `cfg.critic`'s state-value network, one pair per member seed
    (stacked, rlpipe/members.py). Actor first, then critic: the order one-seed runs draw them in.
    With `cfg.encoder` (pixels), both read one shared encoder's `hidden` features (CleanRL's
    ppo_atari, TorchRL's `ActorValueOperator`): the policy operator (encoder, then policy head)
    and the value head alone, which reads the `hidden` that the policy wrote into the same
    tensordict (a loss runs the actor first), so the encoder runs once per minibatch, not twice
    (as TorchRL's PPO Atari example does). `state_value_fn` gives the whole value function."""
    encoder_name, observation = cfg.get("encoder"), env_keys(env).observation
    if encoder_name is None and env.observation_spec[observation].dtype == torch.uint8:
        raise ConfigError("pixel observations (uint8 frames) need an image encoder: algo.encoder=nature_cnn")
    in_key = "hidden" if encoder_name else observation

    def networks():
        nets = {}
        if encoder_name:
            frames = env.observation_spec[observation].shape[-3:]
            nets["encoder"] = ENCODERS[encoder_name](frames[0], frames[-1])
            if cfg.get("init", "torch_default") == "orthogonal":
                orthogonal_init(nets["encoder"], output_gain=2 ** 0.5)
        in_features = nets["encoder"].out_features if encoder_name else observation_size(env)
        activation = ACTIVATIONS[cfg.critic.get("activation", "relu")]
        critic = mlp(in_features, 1, list(cfg.critic.num_cells), activation)
        actor = make_actor(cfg.actor, env, in_features, in_key)
        if cfg.get("init", "torch_default") == "orthogonal":
            orthogonal_init(actor, output_gain=0.01)
            orthogonal_init(critic, output_gain=1.0)
        return nn.ModuleDict({**nets, "actor": actor, "critic": critic})

    nets = build_members(networks, seeds)
    critic = ValueOperator(nets["critic"], in_keys=[in_key])
    if not encoder_name:
        return nets["actor"], critic
    shared = ActorValueOperator(TensorDictModule(nets["encoder"], [observation], ["hidden"]), nets["actor"], critic)
    return shared.get_policy_operator(), shared.get_value_head()


def state_value_fn(actor: TensorDictModuleBase, critic: ValueOperator):
    """observation -> V(observation) as a plain function of the networks (with a shared encoder:
    the actor's encoder, then the value head), for code that computes values outside TensorDict."""
    if critic.in_keys == ["hidden"]:
        encoder, head = actor.module[0].module, critic.module
        return lambda observation: head(encoder(observation))
    return critic.module


def orthogonal_init(module: nn.Module, output_gain: float) -> None:
    """SB3's and CleanRL's PPO init: orthogonal weights with gain sqrt(2) for hidden layers and
    `output_gain` for the last ones (the policy's heads: 0.01, the value's: 1), zero biases. A
    convolution is a hidden layer (torch's orthogonal_ flattens its filters)."""
    linears = [m for m in module.modules() if isinstance(m, nn.Linear | nn.Conv2d)]
    heads = [m for m in module.modules() if isinstance(m, GaussianHeads)]
    # The Gaussian heads' layers, or the last layer (a categorical actor's logits, the value).
    outputs = {id(m) for h in heads for m in h.children() if isinstance(m, nn.Linear)} or {id(linears[-1])}
    for layer in linears:
        nn.init.orthogonal_(layer.weight, gain=output_gain if id(layer) in outputs else 2 ** 0.5)
        nn.init.zeros_(layer.bias)


def first_layer_l2(module: nn.Module, l2: float) -> list[dict]:
    """Parameter groups giving Keras' `kernel_regularizer=l2(l2)` on the first Linear's weight:
    Adam's (coupled) weight_decay adds wd * w to the gradient, the gradient of (wd / 2) * ||w||^2."""
    params = [p for p in module.parameters() if p.requires_grad]
    if l2 == 0:
        return [{"params": params}]
    first = next(m for m in module.modules()
                 if isinstance(m, nn.Linear | StackedLinear | nn.LSTM | nn.GRU | StackedRNNParameters))
    decayed = [first.weight] if isinstance(first, nn.Linear | StackedLinear) else [first.weight_ih_l0]
    rest = [p for p in params if all(p is not d for d in decayed)]
    return [{"params": decayed, "weight_decay": 2 * l2}, {"params": rest}]


def recurrent_env_transforms(actor: ProbabilisticActor) -> list:
    """`InitTracker` and TorchRL's primers of the actor's cell (stacked or not: any submodule with a
    `make_tensordict_primer`)."""
    return [InitTracker(), get_primers_from_module(actor)]

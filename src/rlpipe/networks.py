"""Network builders and the initialisers the source recipes use."""

from __future__ import annotations

import math

import torch
from torch import nn

# Keras' truncated normal keeps draws within 2 std and rescales so the std after truncation is the
# requested one: std_raw = std / 0.8796... (the std of a unit normal truncated to [-2, 2]).
_TRUNCATED_NORMAL_STD = 0.87962566103423978


def keras_variance_scaling_(linear: nn.Linear, scale: float = 2.0) -> None:
    """Like `tf.keras.initializers.VarianceScaling(scale, mode="fan_in", distribution="truncated_normal")`
    with Keras' zero bias. torch's `trunc_normal_` takes absolute bounds, so they are 2 * std here."""
    std = math.sqrt(scale / linear.in_features) / _TRUNCATED_NORMAL_STD
    nn.init.trunc_normal_(linear.weight, mean=0.0, std=std, a=-2.0 * std, b=2.0 * std)
    nn.init.zeros_(linear.bias)


# XLA's tanh (xla/service/llvm_ir/math_ops.cc, EmitFastTanh; Eigen's generic_fast_tanh_float): an
# odd 13/6 rational in x on [-7.9053, 7.9053], beyond which float32 tanh is +-1.
_TANH_CLAMP = 7.90531110763549805
_TANH_P = (-2.76076847742355e-16, 2.00018790482477e-13, -8.60467152213735e-11, 5.12229709037114e-08,
           1.48572235717979e-05, 6.37261928875436e-04, 4.89352455891786e-03)
_TANH_Q = (1.19825839466702e-06, 1.18534705686654e-04, 2.26843463243900e-03, 4.89352518554385e-03)


class _RationalTanh(torch.autograd.Function):
    """tanh by XLA's rational approximation; the backward is tanh's own, g * (1 - y^2), as aten's."""

    @staticmethod
    def forward(x):
        x = x.clamp(-_TANH_CLAMP, _TANH_CLAMP)
        x2 = x * x
        p, q = _TANH_P[0], _TANH_Q[0]
        for a in _TANH_P[1:]:
            p = p * x2 + a
        for b in _TANH_Q[1:]:
            q = q * x2 + b
        return x * p / q

    @staticmethod
    def setup_context(ctx, inputs, output):
        ctx.save_for_backward(output)

    @staticmethod
    def backward(ctx, grad):
        (y,) = ctx.saved_tensors
        return grad * (1 - y * y)


class Tanh(nn.Module):
    """`nn.Tanh`, but compiled (the losses, the rollout) it computes XLA's tanh, the one JAX's (and
    so PureJaxRL's) networks use. Inductor's CPU tanh is SLEEF's `tanhf8_u10`, several times the
    rational's cost per element, and the hidden tanh was most of the compiled PPO graphs' own time
    (docs/implementation.md, "Rational tanh"). Its error is at most 3.2e-7 (tanh's float32 values
    lie 6e-8 apart near +-1). Eager calls (evaluation, K=1 runs with `trainer.compile=false`) keep
    `torch.tanh`: uncompiled, the rational's several ops would be slower."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if torch.compiler.is_compiling():
            return _RationalTanh.apply(x)
        return torch.tanh(x)


ACTIVATIONS = {"relu": nn.ReLU, "tanh": Tanh}


def trunk(in_features: int, num_cells: list[int], activation=nn.ReLU, linear=nn.Linear) -> nn.Sequential:
    """Hidden layers only: Linear (or `linear`, e.g. TorchRL's `NoisyLinear`) + activation for each width."""
    layers: list[nn.Module] = []
    for width in num_cells:
        layers += [linear(in_features, width), activation()]
        in_features = width
    return nn.Sequential(*layers)


def mlp(in_features: int, out_features: int, num_cells: list[int], activation=nn.ReLU,
        linear=nn.Linear) -> nn.Sequential:
    """Hidden layers and a linear output layer."""
    body = trunk(in_features, num_cells, activation, linear)
    return nn.Sequential(*body, linear(num_cells[-1] if num_cells else in_features, out_features))


class DuelingQNetwork(nn.Module):
    """Dueling heads (Wang et al. 2016) on an MLP trunk: Q(s, a) = V(s) + A(s, a) - mean_a A(s, a).
    TorchRL's `DuelingMlpDQNet` builds the same from its own MLP blocks; this one keeps the trunk an
    `nn.Sequential` of `nn.Linear`s, which the tutorial's initialiser and the seed dimension
    (rlpipe/members.py) handle as they handle `mlp`. With `atoms` (C51), each head gives logits
    per atom and they combine atom by atom, as in Rainbow: [..., atoms, actions]."""

    def __init__(self, in_features: int, actions: int, num_cells: list[int], activation=nn.ReLU,
                 atoms: int | None = None, linear=nn.Linear):
        super().__init__()
        self.trunk = trunk(in_features, num_cells, activation, linear)
        width = num_cells[-1] if num_cells else in_features
        self.atoms, self.actions = atoms, actions
        self.value = linear(width, atoms or 1)
        self.advantage = linear(width, actions * (atoms or 1))

    def forward(self, observation):
        features = self.trunk(observation)
        advantage = self.advantage(features)
        value = self.value(features)
        if self.atoms is not None:
            advantage, value = advantage.unflatten(-1, (self.atoms, self.actions)), value.unsqueeze(-1)
        return value + advantage - advantage.mean(-1, keepdim=True)


class DistributionalQNetwork(nn.Module):
    """C51's output layout on a network with `atoms x actions` outputs: logits over the return
    atoms for each action, [..., atoms, actions], as TorchRL's `DistributionalQValueActor` reads them."""

    def __init__(self, net: nn.Module, atoms: int, actions: int):
        super().__init__()
        self.net, self.atoms, self.actions = net, atoms, actions

    def forward(self, observation):
        return self.net(observation).unflatten(-1, (self.atoms, self.actions))


def init_tf_agents_q_network(net: nn.Module, output_weight_range: float = 0.03, output_bias: float = -0.2) -> None:
    """The tutorial's Q-network init: VarianceScaling(2.0) hidden layers, U(-r, r) output weights,
    constant output bias (for dueling heads: the advantage head; the value head is an output too)."""
    if isinstance(net, DistributionalQNetwork):
        net = net.net
    if isinstance(net, DuelingQNetwork):
        hidden, outputs = [m for m in net.trunk if isinstance(m, nn.Linear)], [net.value, net.advantage]
    else:
        linears = [m for m in net if isinstance(m, nn.Linear)]
        hidden, outputs = linears[:-1], linears[-1:]
    for layer in hidden:
        keras_variance_scaling_(layer, scale=2.0)
    for layer in outputs:
        nn.init.uniform_(layer.weight, -output_weight_range, output_weight_range)
        nn.init.constant_(layer.bias, output_bias)


class Concat(nn.Module):
    """observation, action -> one Q-network input."""

    def forward(self, observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return torch.cat([observation, action], -1)


def state_action_value_network(observations: int, actions: int, num_cells: list[int], in_keys: list):
    """Q(s, a) for continuous actions (SAC's and TD3's critics): an MLP on [observation, action]
    (`in_keys`, the env's) writing `state_action_value`, the key TorchRL's SACLoss and TD3Loss read."""
    from tensordict.nn import TensorDictModule, TensorDictSequential

    return TensorDictSequential(
        TensorDictModule(Concat(), list(in_keys), ["observation_action"]),
        TensorDictModule(mlp(observations + actions, 1, list(num_cells)), ["observation_action"],
                         ["state_action_value"]))


class NatureCNN(nn.Module):
    """The DQN paper's encoder (Mnih et al. 2015), CleanRL's and SB3's for Atari: uint8 frames
    [..., C, H, W] scaled to [0, 1], conv 32x8x8 stride 4, 64x4x4 stride 2, 64x3x3 stride 1, each
    with a ReLU, then a 512-unit ReLU layer. Any leading dims (a member-major batch, time)."""

    def __init__(self, in_channels: int = 4, screen_size: int = 84, features: int = 512):
        super().__init__()
        self.convs = nn.Sequential(nn.Conv2d(in_channels, 32, 8, stride=4), nn.ReLU(),
                                   nn.Conv2d(32, 64, 4, stride=2), nn.ReLU(),
                                   nn.Conv2d(64, 64, 3, stride=1), nn.ReLU())
        side = ((screen_size - 8) // 4 + 1 - 4) // 2 + 1 - 2  # 84 -> 20 -> 9 -> 7
        self.linear = nn.Linear(64 * side * side, features)
        self.out_features = features

    @classmethod
    def stack_members(cls, nets: list[NatureCNN]) -> nn.Module:
        from rlpipe.stacked import StackedNatureCNN

        return StackedNatureCNN(nets)

    def forward(self, frames: torch.Tensor) -> torch.Tensor:
        lead = frames.shape[:-3]
        x = frames.reshape(-1, *frames.shape[-3:]).to(torch.float32) / 255.0
        return torch.relu(self.linear(self.convs(x).flatten(1))).reshape(*lead, -1)


ENCODERS = {"nature_cnn": NatureCNN}


class EncodedQNetwork(nn.Module):
    """Q-heads (an MLP, dueling or C51 heads) on an image encoder's features: DQN on pixels. Not an
    `nn.Sequential`: stacked for members (rlpipe/members.py), a Sequential views its input as flat
    features, and the encoder takes frames."""

    def __init__(self, encoder: nn.Module, head: nn.Module):
        super().__init__()
        self.encoder, self.head = encoder, head

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        return self.head(self.encoder(observation))

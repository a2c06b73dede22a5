"""Network builders and the initialisers the source recipes use."""

from __future__ import annotations

import math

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


ACTIVATIONS = {"relu": nn.ReLU, "tanh": nn.Tanh}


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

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


def trunk(in_features: int, num_cells: list[int], activation=nn.ReLU) -> nn.Sequential:
    """Hidden layers only: Linear + activation for each width."""
    layers: list[nn.Module] = []
    for width in num_cells:
        layers += [nn.Linear(in_features, width), activation()]
        in_features = width
    return nn.Sequential(*layers)


def mlp(in_features: int, out_features: int, num_cells: list[int], activation=nn.ReLU) -> nn.Sequential:
    """Hidden layers and a linear output layer."""
    body = trunk(in_features, num_cells, activation)
    return nn.Sequential(*body, nn.Linear(num_cells[-1] if num_cells else in_features, out_features))


def init_tf_agents_q_network(net: nn.Sequential, output_weight_range: float = 0.03, output_bias: float = -0.2) -> None:
    """The tutorial's Q-network init: VarianceScaling(2.0) hidden layers, U(-r, r) output weights,
    constant output bias."""
    linears = [m for m in net if isinstance(m, nn.Linear)]
    for hidden in linears[:-1]:
        keras_variance_scaling_(hidden, scale=2.0)
    nn.init.uniform_(linears[-1].weight, -output_weight_range, output_weight_range)
    nn.init.constant_(linears[-1].bias, output_bias)

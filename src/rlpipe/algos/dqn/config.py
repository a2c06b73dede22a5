"""DQN's config: the DQN family up to Rainbow, each option a key (rlpipe/algos/dqn/agent.py builds it)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from rlpipe.algos.shared_config import AlgoConfig, ReplayAlgoConfig
from rlpipe.settings import (
    HEAD_CELLS,
    Checked,
    above,
    at_least,
    count,
    need,
    nested,
    nullable,
    one_of,
    redefault,
    setting,
    within,
)


@dataclass
class TargetUpdateConfig(Checked):
    period: int = setting(1000, at_least(1))  # hard update: target <- online every `period` gradient steps
    tau: float | None = setting(None, within(0, 1, "(]"))  # set: a soft (Polyak) update every step instead


@dataclass
class ExplorationConfig(Checked):  # epsilon-greedy, annealed linearly per gradient step
    eps_init: float = setting(1.0, within(0, 1))
    eps_end: float = setting(0.01, within(0, 1))
    annealing_steps: int = setting(25_000, count(1))  # gradient steps from eps_init to eps_end
    base_epsilon: float = setting(0.0, within(0, 1))  # floor: random with prob eps + (1 - eps) * base_epsilon

    def rules(self, root: Any, prefix: str) -> None:
        need(self.eps_end <= self.eps_init, f"{prefix}eps_end", self.eps_end, f"<= {prefix}eps_init={self.eps_init}")


@dataclass
class PrioritizedReplayConfig(Checked):  # proportional prioritized replay (rlpipe/prioritized.py); off: uniform
    enabled: bool = False
    alpha: float = setting(0.6, at_least(0))  # P(i) ~ (|TD error| + eps)^alpha (Schaul et al. 2016)
    beta: float = setting(0.4, within(0, 1))  # importance weights (N P(i))^-beta, beta annealed linearly to 1
    eps: float = setting(1.0e-6, above(0))  # added to |TD error|: no transition's probability falls to 0


@dataclass
class DistributionalConfig(Checked):  # C51 (Bellemare et al. 2017): TorchRL's DistributionalDQNLoss
    enabled: bool = False  # its next action is the online network's (double DQN); the loss is cross-entropy
    atoms: int = setting(51, count(2))  # points of the return distribution's support
    v_min: float = -10.0  # the support's range: should cover the env's discounted returns
    v_max: float = 10.0

    def rules(self, root: Any, prefix: str) -> None:
        need(self.v_min < self.v_max, f"{prefix}v_min", self.v_min, f"< {prefix}v_max={self.v_max}")


@dataclass
class QNetworkConfig(Checked):
    num_cells: list[int] = setting([100, 50], HEAD_CELLS)  # hidden layer widths (after the encoder, if any)
    # pixels: an image encoder under the heads (the DQN paper's Nature CNN: CleanRL's dqn_atari)
    encoder: str | None = setting(None, nullable(one_of("nature_cnn")))
    # tf_agents: VarianceScaling(2.0) hidden, U(-output_weight_range, +) output, bias output_bias; or torch_default
    init: str = setting("tf_agents", one_of("tf_agents", "torch_default"))
    output_weight_range: float = setting(0.03, at_least(0))
    output_bias: float = -0.2
    dueling: bool = False  # value + advantage heads on the shared hidden layers: Q = V + A - mean(A)
    # Noisy nets (Fortunato et al. 2018): every layer a TorchRL NoisyLinear, its noise redrawn after each step
    noisy: bool = False
    noisy_std: float = setting(0.5, above(0))  # initial noise scale (sigma_0)

    def rules(self, root: Any, prefix: str) -> None:
        if self.noisy:
            need(self.init == "torch_default", f"{prefix}init", self.init,
                 f"torch_default with {prefix}noisy=true (NoisyLinear initialises its own means and scales)")


@dataclass
class DQNConfig(ReplayAlgoConfig):  # rlpipe/algos/dqn/agent.py; conf/tuned/dqn_<env>.yaml set the tuned recipes
    name: str = "dqn"
    lr: float = setting(5e-4, above(0))
    lr_end_factor: float = redefault(AlgoConfig, "lr_end_factor", 0.1)
    double_dqn: bool = True  # the next action from the online network, its value from the target network
    target_update: TargetUpdateConfig = nested(TargetUpdateConfig)
    exploration: ExplorationConfig = nested(ExplorationConfig)
    q_network: QNetworkConfig = nested(QNetworkConfig)
    prioritized_replay: PrioritizedReplayConfig = nested(PrioritizedReplayConfig)
    distributional: DistributionalConfig = nested(DistributionalConfig)

    def rules(self, root: Any, prefix: str) -> None:
        super().rules(root, prefix)
        if self.distributional.enabled:
            need(self.double_dqn, f"{prefix}double_dqn", self.double_dqn,
                 f"true with {prefix}distributional.enabled=true (TorchRL's DistributionalDQNLoss takes the next "
                 "action from the online network)")

"""SAC's config: SB3's SAC defaults (rlpipe/algos/sac/agent.py builds it)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from rlpipe.algos.shared_config import ActorCriticReplayConfig
from rlpipe.settings import (
    CELLS,
    Checked,
    Range,
    above,
    at_least,
    nested,
    number,
    setting,
)


@dataclass
class SACActorConfig(Checked):
    num_cells: list[int] = setting([256, 256], CELLS)
    lr: float = setting(3e-4, above(0))
    min_scale: float = setting(1e-4, above(0))  # the scale's floor (softplus biased to 1 at 0, as TorchRL's SAC)


@dataclass
class SACCriticConfig(Checked):
    num_cells: list[int] = setting([256, 256], CELLS)  # each of the two Q-networks
    lr: float = setting(3e-4, above(0))


@dataclass
class OUNoiseConfig(Checked):  # Ornstein-Uhlenbeck noise on the collected actions (off: the actor's own)
    enabled: bool = False  # noise += theta (0 - noise) dt + sigma sqrt(dt) N(0, 1) per step, reset per episode
    sigma: float = setting(0.5, at_least(0))
    theta: float = setting(0.15, at_least(0))
    dt: float = setting(1e-2, above(0))


@dataclass
class SACConfig(ActorCriticReplayConfig):  # rlpipe/algos/sac/agent.py; SB3 defaults; conf/tuned/sac_<env>.yaml: RL Zoo
    name: str = "sac"
    learn_alpha: bool = True  # the entropy temperature is learned towards target_entropy
    alpha_init: float = setting(1.0, above(0))
    alpha_lr: float = setting(3e-4, above(0))
    # auto: -(action dims); or a number
    target_entropy: Any = setting("auto", Range(lambda v: v == "auto" or number(v), "auto or a number"))
    actor: SACActorConfig = nested(SACActorConfig)
    critic: SACCriticConfig = nested(SACCriticConfig)
    ou_noise: OUNoiseConfig = nested(OUNoiseConfig)

"""A2C's config: the report's values as defaults (rlpipe/algos/a2c/agent.py builds it)."""

from __future__ import annotations

from dataclasses import dataclass

from rlpipe.algos.shared_config import ActorConfig, AlgoConfig, CriticConfig
from rlpipe.settings import (
    LOSS,
    at_least,
    count,
    nested,
    one_of,
    setting,
    within,
)


@dataclass
class A2CConfig(AlgoConfig):  # rlpipe/algos/a2c/agent.py: one update per batch of env.num_envs x num_steps frames
    name: str = "a2c"
    updates_per_batch: int = setting(1, count(1))
    num_steps: int = setting(32, count(1))  # steps per env copy per update (the report's num_steps)
    gae_lambda: float = setting(1.0, within(0, 1))  # 1.0: returns bootstrapped at the segment end, A = G - V(s)
    # the value of the state after the segment; last_state: the report code's V(s_{T-1})
    bootstrap: str = setting("next_state", one_of("next_state", "last_state"))
    entropy_coef: float = setting(0.01, at_least(0))
    critic_coef: float = setting(0.5, at_least(0))  # the critic loss's weight
    loss_critic_type: str = setting("l2", LOSS)
    actor: ActorConfig = nested(ActorConfig)  # the report's: 128-64-32, lr 5e-5
    critic: CriticConfig = nested(CriticConfig)  # the report's: 128-64, lr 1e-2

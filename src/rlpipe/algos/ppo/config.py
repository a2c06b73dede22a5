"""PPO's config: SB3's PPO defaults (rlpipe/algos/ppo/agent.py builds it)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from rlpipe.algos.shared_config import ActorConfig, AlgoConfig, CriticConfig
from rlpipe.settings import (
    LOSS,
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
class PPOConfig(AlgoConfig):  # rlpipe/algos/ppo/agent.py; defaults: SB3's PPO; conf/tuned/ppo_<env>.yaml: RL Zoo's
    name: str = "ppo"
    num_steps: int = setting(2048, count(1))  # steps per env copy per batch (SB3's n_steps)
    num_epochs: int = setting(10, count(1))  # passes of shuffled minibatches over each batch
    batch_size: int = setting(64, count(1))  # minibatch frames per member; must divide num_steps x env.num_envs
    gae_lambda: float = setting(0.95, within(0, 1))
    clip_epsilon: float = setting(0.2, within(0, 1, "()"))
    clip_end_factor: float = setting(1.0, within(0, 1))  # clip_epsilon anneals linearly to clip_epsilon * this
    clip_value: float | None = setting(None, nullable(above(0)))  # +-clip_value around the collected values
    normalize_advantage: bool = True  # per member and minibatch
    entropy_coef: float = setting(0.0, at_least(0))
    critic_coef: float = setting(0.5, at_least(0))
    loss_critic_type: str = setting("l2", LOSS)
    max_grad_norm: float | None = redefault(AlgoConfig, "max_grad_norm", 0.5)  # per member
    # orthogonal: SB3's and CleanRL's init (gain sqrt 2 hidden, 0.01 policy heads, 1 value head, zero biases)
    init: str = setting("torch_default", one_of("torch_default", "orthogonal"))
    # pixels: an image encoder shared by actor and critic (CleanRL's ppo_atari); their num_cells follow it
    encoder: str | None = setting(None, nullable(one_of("nature_cnn")))
    actor: ActorConfig = nested(ActorConfig, num_cells=[64, 64], lr=3e-4, activation="tanh")  # SB3's
    critic: CriticConfig = nested(CriticConfig, num_cells=[64, 64], lr=3e-4, activation="tanh")

    def rules(self, root: Any, prefix: str) -> None:
        need(self.actor.network == "mlp", f"{prefix}actor.network", self.actor.network,
             "mlp for algo=ppo (shuffled minibatches cut the sequences a recurrent actor needs)")
        frames = self.num_steps * root.env.num_envs
        need(frames % self.batch_size == 0, f"{prefix}batch_size", self.batch_size,
             f"a divisor of the frames each batch holds per member (algo.num_steps x env.num_envs = {frames})")

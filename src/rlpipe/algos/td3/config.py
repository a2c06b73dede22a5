"""TD3's config: SB3's TD3 defaults; DDPG is a setting of it (rlpipe/algos/td3/agent.py builds it)."""

from __future__ import annotations

from dataclasses import dataclass

from rlpipe.algos.shared_config import ActorCriticReplayConfig
from rlpipe.settings import (
    CELLS,
    Checked,
    above,
    at_least,
    count,
    nested,
    setting,
)


@dataclass
class TD3NetworkConfig(Checked):
    num_cells: list[int] = setting([400, 300], CELLS)  # the actor's, and each Q-network's (SB3's TD3: [400, 300])
    lr: float = setting(1e-3, above(0))


@dataclass
class TD3Config(ActorCriticReplayConfig):  # rlpipe/algos/td3/agent.py; defaults: SB3's TD3; DDPG: policy_delay=1,
    # target_policy_noise=0, num_qvalue_nets=1 (SB3's DDPG is that TD3)
    name: str = "td3"
    policy_delay: int = setting(2, count(1))  # critic steps per actor and target-network step
    num_qvalue_nets: int = setting(2, count(1))  # clipped double Q: the target is the least of them
    # In units of each action's half range, as SB3 (normalised actions) and CleanRL (action_scale) have
    # them: Humanoid's +-0.4 torques get std 0.2 x 0.4.
    target_policy_noise: float = setting(0.2, at_least(0))  # target-policy smoothing's std
    target_noise_clip: float = setting(0.5, at_least(0))  # ... clipped to +-this
    exploration_noise: float = setting(0.1, at_least(0))  # Gaussian on collected actions (RL Zoo's, CleanRL's)
    actor: TD3NetworkConfig = nested(TD3NetworkConfig)
    critic: TD3NetworkConfig = nested(TD3NetworkConfig)

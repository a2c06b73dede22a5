"""Typed schemas for the Hydra configs (structured configs): Hydra checks every value's type and
rejects unknown keys when composing, before anything runs; `config.py` then checks the ranges.

Registered in Hydra's ConfigStore on `import rlpipe`; the YAML files name their schema first in
their defaults list (`config_schema`, `algo/<name>_schema`, `env/env_schema`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING


@dataclass
class TrainerConfig:
    iterations: int = 150_000
    eval_every: int = 1000
    eval_episodes: int = 10
    final_eval_episodes: int = 100
    final_policy: str = "validated"
    validation_candidates: int = 5
    validation_episodes: int = 50
    log_every: int = 200
    checkpoint_every: int = 10_000
    keep_checkpoints: int = 3
    compile: bool = True
    compile_options: dict[str, Any] = field(default_factory=dict)  # torch.compile's inductor options
    torch_threads: int = 1
    progress_bar: bool = True
    video_every: int | None = None


@dataclass
class EnvConfig:
    name: str = MISSING
    backend: str = "gymnasium"  # or torch: rlpipe/torch_envs.py (its TORCH_ENVS)
    kwargs: dict[str, Any] = field(default_factory=dict)
    max_episode_steps: int = MISSING
    num_envs: int = 1
    truncation_is_terminal: bool = False
    normalize_observations: bool = False
    observation_stats_steps: int = 0  # random steps per copy whose mean/std normalise observations; 0: off
    reward_shaping: Any = None  # a Transform to instantiate (`_target_` and its arguments), or null
    plot_ylim: list[float] | None = None
    success: Any = None  # terminated | truncated | a minimum return


@dataclass
class TargetUpdateConfig:
    period: int = 1000
    tau: float | None = None


@dataclass
class ExplorationConfig:
    eps_init: float = 1.0
    eps_end: float = 0.01
    annealing_steps: int = 25_000
    base_epsilon: float = 0.0


@dataclass
class PrioritizedReplayConfig:
    enabled: bool = False
    alpha: float = 0.6  # priority exponent (Schaul et al. 2016's proportional variant)
    beta: float = 0.4  # importance-weight exponent at the start, annealed linearly to 1 over the run
    eps: float = 1.0e-6  # added to |TD error|: no transition's probability falls to 0


@dataclass
class DistributionalConfig:
    enabled: bool = False
    atoms: int = 51
    v_min: float = -10.0
    v_max: float = 10.0


@dataclass
class QNetworkConfig:
    num_cells: list[int] = field(default_factory=lambda: [100, 50])
    init: str = "tf_agents"
    output_weight_range: float = 0.03
    output_bias: float = -0.2
    dueling: bool = False  # value and advantage heads (rlpipe/networks.py DuelingQNetwork)
    noisy: bool = False  # every layer a TorchRL NoisyLinear (learned, factorised weight noise)
    noisy_std: float = 0.5  # NoisyLinear's std_init (Fortunato et al.'s sigma_0)


@dataclass
class AlgoConfig:
    """What the trainer reads of every algorithm; each algorithm's schema adds its own keys."""

    name: str = MISSING
    builder: str = MISSING  # the module function that builds the Agent
    gamma: float = 0.99
    lr_end_factor: float = 1.0
    max_grad_norm: float | None = None


@dataclass
class ReplayAlgoConfig(AlgoConfig):
    """What the off-policy algorithms share (rlpipe/replay.py): collection per iteration, gradient
    steps per iteration, and the replay buffer's draws, size and random warm-up."""

    frames_per_batch: int = 4
    updates_per_batch: int = 1
    batch_size: int = 256
    buffer_size: int = 100_000
    init_random_frames: int = 10_000
    loss_function: str = "l2"
    n_steps: int = 1  # n-step returns (rlpipe/replay.py NStepTransitions); 1: one-step TD targets


@dataclass
class DQNConfig(ReplayAlgoConfig):
    name: str = "dqn"
    builder: str = "rlpipe.algos.dqn.make_agent"
    lr: float = 5e-4
    double_dqn: bool = False
    target_update: TargetUpdateConfig = field(default_factory=TargetUpdateConfig)
    exploration: ExplorationConfig = field(default_factory=ExplorationConfig)
    q_network: QNetworkConfig = field(default_factory=QNetworkConfig)
    prioritized_replay: PrioritizedReplayConfig = field(default_factory=PrioritizedReplayConfig)
    distributional: DistributionalConfig = field(default_factory=DistributionalConfig)


@dataclass
class ActorConfig:
    network: str = "mlp"
    num_cells: list[int] = field(default_factory=lambda: [128, 64, 32])
    distribution: str = "auto"
    min_scale: float = 1e-4
    lr: float = 5e-5
    l2: float = 0.0
    activation: str = "relu"  # relu | tanh (rlpipe/networks.py ACTIVATIONS)
    scale: str = "state"  # Gaussian scale: state (softplus head) | parameter (state-independent, SB3's)


@dataclass
class CriticConfig:
    num_cells: list[int] = field(default_factory=lambda: [128, 64])
    lr: float = 1e-2
    l2: float = 0.0
    activation: str = "relu"


@dataclass
class A2CConfig(AlgoConfig):
    name: str = "a2c"
    builder: str = "rlpipe.algos.a2c.make_agent"
    updates_per_batch: int = 1
    num_steps: int = 32
    gae_lambda: float = 1.0
    bootstrap: str = "next_state"
    entropy_coef: float = 0.01
    critic_coef: float = 0.5
    loss_critic_type: str = "l2"
    actor: ActorConfig = field(default_factory=ActorConfig)
    critic: CriticConfig = field(default_factory=CriticConfig)


@dataclass
class PPOConfig(AlgoConfig):
    name: str = "ppo"
    builder: str = "rlpipe.algos.ppo.make_agent"
    num_steps: int = 2048  # steps per env copy per batch (SB3's n_steps)
    num_epochs: int = 10
    batch_size: int = 64  # minibatch frames per member
    gae_lambda: float = 0.95
    clip_epsilon: float = 0.2
    clip_end_factor: float = 1.0  # clip_epsilon anneals linearly to clip_epsilon * clip_end_factor
    clip_value: float | None = None  # value clipping threshold; null: none (SB3's default)
    normalize_advantage: bool = True
    entropy_coef: float = 0.0
    critic_coef: float = 0.5
    loss_critic_type: str = "l2"
    max_grad_norm: float | None = 0.5
    init: str = "torch_default"  # or orthogonal (SB3's and CleanRL's PPO init: rlpipe/policies.py)
    actor: ActorConfig = field(default_factory=ActorConfig)
    critic: CriticConfig = field(default_factory=CriticConfig)


@dataclass
class SACActorConfig:
    num_cells: list[int] = field(default_factory=lambda: [256, 256])
    lr: float = 3e-4
    min_scale: float = 1e-4


@dataclass
class SACCriticConfig:
    num_cells: list[int] = field(default_factory=lambda: [256, 256])
    lr: float = 3e-4


@dataclass
class OUNoiseConfig:
    enabled: bool = False
    sigma: float = 0.5
    theta: float = 0.15
    dt: float = 1e-2


@dataclass
class SACConfig(ReplayAlgoConfig):
    name: str = "sac"
    builder: str = "rlpipe.algos.sac.make_agent"
    frames_per_batch: int = 1
    buffer_size: int = 1_000_000
    init_random_frames: int = 100
    tau: float = 0.005
    learn_alpha: bool = True
    alpha_init: float = 1.0
    alpha_lr: float = 3e-4
    target_entropy: Any = "auto"  # auto: -(action dims); or a number
    actor: SACActorConfig = field(default_factory=SACActorConfig)
    critic: SACCriticConfig = field(default_factory=SACCriticConfig)
    ou_noise: OUNoiseConfig = field(default_factory=OUNoiseConfig)


@dataclass
class PrunerConfig:
    type: str = "median"  # median | successive_halving | none
    warmup_evaluations: int = 5  # periodic evaluations before any trial is pruned
    startup_trials: int = 3  # trials that run to the end before the median pruner prunes


@dataclass
class SearchConfig:
    """src/search.py's settings (rlpipe/search.py)."""

    study_name: str = "search"
    dir: str | None = None  # default: outputs/searches/<study_name>
    n_trials: int = 20  # finished trials (complete or pruned) the search ends with
    n_jobs: int = 1  # trial processes at a time, sharing the study's journal
    objective: str = "mean"  # of the members' final returns: mean | iqm
    direction: str = "maximize"
    sampler_seed: int = 0
    resume: bool = False
    backend: str = "optuna"  # optuna | ray
    ray_address: str | None = None
    pruner: PrunerConfig = field(default_factory=PrunerConfig)
    space: dict[str, Any] = field(default_factory=dict)  # config key -> {type, low, high, log} | {type, choices}


@dataclass
class Config:
    seed: int = 0
    num_seeds: int = 1  # members trained in one process, seeds seed .. seed + num_seeds - 1
    device: str = "cpu"  # networks, loss, replay storage and torch-native envs
    resume: str | None = None
    init_from: str | None = None  # a shipped agent's name or a run directory: its weights start this run's
    init_from_parts: str = "all"  # all: every network it was trained with (critics too) | policy: the policy alone
    trainer: TrainerConfig = field(default_factory=TrainerConfig)
    algo: Any = MISSING
    env: Any = MISSING
    collector: Any = MISSING  # TorchRL collector arguments: passed through to it as they are
    logger: Any = MISSING
    search: SearchConfig | None = None  # src/search.py's (an experiment's search: block); training ignores it


ALGO_SCHEMAS = {"dqn": DQNConfig, "a2c": A2CConfig, "ppo": PPOConfig, "sac": SACConfig}


def unknown_key(node: dict, schema: type, prefix: str = "") -> str | None:
    """The first key of `node` that `schema` (a dataclass) does not declare, recursing into nested
    dataclass fields: Hydra's `+key=value` adds keys even to a typed config, where a typo must fail."""
    fields = {f.name: f for f in dataclasses.fields(schema)}
    for key, value in node.items():
        if key not in fields:
            return f"{prefix}{key}"
        sub = fields[key].default_factory if fields[key].default_factory is not dataclasses.MISSING else None
        if isinstance(value, dict) and sub is not None and dataclasses.is_dataclass(sub):
            found = unknown_key(value, sub, f"{prefix}{key}.")
            if found is not None:
                return found
    return None


def register() -> None:
    cs = ConfigStore.instance()
    cs.store(name="config_schema", node=Config)
    for name, node in ALGO_SCHEMAS.items():  # algo/<name>_schema, named first in conf/algo/<name>.yaml
        cs.store(group="algo", name=f"{name}_schema", node=node)
    cs.store(group="env", name="env_schema", node=EnvConfig)

"""The config's one home: every key's default, one-line doc and range live in the dataclass of its
group, and nowhere else (the YAMLs under conf/ set only what differs; tests/test_config_homes.py
fails on a default set twice). This module holds the run's, the trainer's, the env's, the logger's
and the search's classes; each algorithm's lives in its package (rlpipe/algos/<name>/config.py),
and is re-exported here under its old name.

Why dataclasses rather than YAML: a key's type, default, doc and allowed values sit next to each other,
in Python, where they are checked; one class per config group, as BenchMARL and CleanRL do; and
Hydra's ConfigStore composes them as the base of each group (`import rlpipe` registers them:
`config_schema`, `algo/<name>_schema`, `env/env_schema`, named first in each YAML's defaults list).
Hydra refuses wrong types and unknown keys while composing; `config.check_config` then runs each
class's `check` (rlpipe/settings.py): every field's declared range, then the class's `rules`
between fields. Runs saved by older builds get the keys they lack from config.saved_config.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING

from rlpipe.algos import ALGORITHMS, algorithm
from rlpipe.algos.a2c.config import A2CConfig
from rlpipe.algos.dqn.config import (
    DistributionalConfig,
    DQNConfig,
    ExplorationConfig,
    PrioritizedReplayConfig,
    QNetworkConfig,
    TargetUpdateConfig,
)
from rlpipe.algos.ppo.config import PPOConfig
from rlpipe.algos.sac.config import OUNoiseConfig, SACActorConfig, SACConfig, SACCriticConfig
from rlpipe.algos.shared_config import ActorConfig, ActorCriticReplayConfig, AlgoConfig, CriticConfig, ReplayAlgoConfig
from rlpipe.algos.td3.config import TD3Config, TD3NetworkConfig
from rlpipe.errors import ConfigError
from rlpipe.settings import (  # noqa: F401  (re-exported: the helpers' old home)
    ACTIVATION,
    CELLS,
    HEAD_CELLS,
    LOSS,
    Checked,
    Range,
    above,
    at_least,
    count,
    need,
    nested,
    nested_default,
    nullable,
    number,
    one_of,
    redefault,
    setting,
    within,
)

__all__ = [  # the algorithms' config classes, re-exported from their packages
    "A2CConfig", "ActorConfig", "ActorCriticReplayConfig", "AlgoConfig", "CriticConfig", "DQNConfig",
    "DistributionalConfig", "ExplorationConfig", "OUNoiseConfig", "PPOConfig", "PrioritizedReplayConfig",
    "QNetworkConfig", "ReplayAlgoConfig", "SACActorConfig", "SACConfig", "SACCriticConfig", "TD3Config",
    "TD3NetworkConfig", "TargetUpdateConfig",
]


@dataclass
class TrainerConfig(Checked):  # rlpipe/trainer.py
    iterations: int = setting(150_000, count(1))  # each: one collector batch (algo.frames_per_batch) + updates
    eval_every: int = setting(1000, count(1))  # iterations between greedy evaluations
    eval_episodes: int = setting(10, count(1))  # episodes per periodic evaluation
    # per_evaluation: each periodic evaluation resets its copies with seeds of its own and ends when every copy has
    # played an episode; continued (older runs' protocol): their streams run on, each stepping max_episode_steps
    eval_seeds: str = setting("per_evaluation", one_of("per_evaluation", "continued"))
    final_eval_episodes: int = setting(100, count(1))  # episodes of the final evaluation (summary.json)
    # The weights the final return reports (summary.json holds each): validated (the best of the validation_candidates
    # best-evaluated weights and the last, re-evaluated on validation_episodes episodes), best_eval, or last
    final_policy: str = setting("validated", one_of("best_eval", "last", "validated"))
    validation_candidates: int = setting(5, count(1))
    validation_episodes: int = setting(50, count(1))
    log_every: int = setting(200, count(1))  # iterations between metrics.csv rows
    checkpoint_every: int = setting(10_000, count(1))  # iterations between checkpoints/iter_*.pt
    keep_checkpoints: int = setting(3, count(1))  # the newest ones kept
    compile: bool = True  # torch.compile the update step (compiled once at the start; faster updates)
    # torch.compile's backend: inductor generates kernels; aot_eager traces (the Python overhead goes) and runs
    # PyTorch's own kernels, faster for SAC's and TD3's wide MLPs here (docs/algorithms/td3.md)
    compile_backend: str = setting("inductor", one_of("inductor", "aot_eager"))
    # torch.compile's inductor options (compile_backend=inductor only), nested: {cpp: {simdlen: 1}}, or
    # +trainer.compile_options.cpp.simdlen=1
    compile_options: dict[str, Any] = setting({})
    torch_threads: int = setting(1, count(1))  # small networks: one thread per run is fastest, runs share cores
    progress_bar: bool = True
    video_every: int | None = setting(None, nullable(count(1)))  # iterations between filmed episodes; null: none


@dataclass
class RunningNormConfig(Checked):  # rlpipe/running_norm.py: SB3's VecNormalize, one statistic per member
    observation: bool = False  # observations by their running mean and std
    reward: bool = False  # rewards by the running std of each copy's discounted return
    gamma: float | None = setting(None, nullable(within(0, 1, "(]")))  # that return's discount; null: algo.gamma
    clip_observation: float = setting(10.0, above(0))
    clip_reward: float = setting(10.0, above(0))
    epsilon: float = setting(1e-8, above(0))

    def rules(self, root: Any, prefix: str) -> None:
        if not (self.observation or self.reward):
            return
        on = f"{prefix}observation/reward=true"
        # A replay buffer would keep observations and rewards scaled by statistics long gone (SB3
        # stores raw ones and normalises each draw); the on-policy batches are used once, fresh.
        on_policy = [name for name, spec in ALGORITHMS.items() if spec.on_policy]
        need(algorithm(root.algo.name).on_policy, "algo", root.algo.name,
             f"an on-policy algorithm ({', '.join(on_policy)}) with {on}")
        workers = int(root.collector.get("num_workers", 1))
        need(workers == 1, "collector.num_workers", workers,
             f"1 with {on}: the statistics live in this process, and worker processes step their own envs")
        need(root.env.observation_stats_steps == 0 or not self.observation, "env.observation_stats_steps",
             root.env.observation_stats_steps, f"0 with {prefix}observation=true (one observation normalisation)")


@dataclass
class AtariConfig(Checked):  # rlpipe/envs/atari.py: the standard preprocessing (CleanRL's, SB3's AtariWrapper)
    noop_max: int = setting(30, count(0, "0: off"))  # 1..noop_max no-op frames after each reset
    frame_skip: int = setting(4, count(1))  # frames per agent step, the last two max-pooled
    screen_size: int = setting(84, count(8))  # grayscale frames resized to screen_size x screen_size
    frame_stack: int = setting(4, count(1))  # the newest frames the agent sees (TorchRL's CatFrames)
    fire_reset: bool = True  # FIRE after each reset and lost life, in games that have it
    end_of_life: bool = True  # training: a lost life ends the value targets' episode (the game goes on)
    clip_rewards: bool = True  # training: rewards clipped to [-1, 1]


@dataclass
class EnvConfig(Checked):  # rlpipe/envs/; conf/env/<name>.yaml set what differs
    name: str = MISSING  # the Gymnasium id
    backend: str = setting("gymnasium", one_of("torch", "gymnasium"))  # torch: rlpipe/torch_envs.py TORCH_ENVS
    kwargs: dict[str, Any] = setting({})  # passed to gymnasium.make (e.g. continuous: true)
    max_episode_steps: int = setting(MISSING, count(1))  # the time limit; evaluation episodes end here too
    num_envs: int = setting(4, count(1))  # copies stepped per collector call (4 frames in one TorchRL call)
    truncation_is_terminal: bool = False  # true: time-limit ends count as terminal in training (TF-Agents')
    normalize_observations: bool = False  # observation bounds mapped onto [-1, 1]
    observation_stats_steps: int = setting(0, count(0, "0: off"))  # random steps per copy: mean/std normalise
    running_norm: RunningNormConfig = nested(RunningNormConfig)
    reward_shaping: Any = None  # a training-env Transform to instantiate (`_target_` and its arguments), or null
    plot_ylim: list[float] | None = None  # the training curve's y range
    success: Any = None  # evaluation success: terminated | truncated | a minimum return
    game: str | None = None  # env=atari: the ALE game (python -m rlpipe.atari lists them); name is ALE/<game>-v5
    atari: AtariConfig | None = None  # env=atari's preprocessing (rlpipe/envs/atari.py); null: none

    def rules(self, root: Any, prefix: str) -> None:
        from rlpipe.envs.registry import family_of

        family_of(self).rules(self, prefix)  # the family's own checks (its id, Atari's game)
        shaping = self.reward_shaping if isinstance(self.reward_shaping, dict) else {}
        if shaping.get("form") is not None:
            need(shaping["form"] in ("bonus", "potential"), f"{prefix}reward_shaping.form", shaping["form"],
                 "bonus or potential")
        if self.success is not None:
            need(self.success in ("terminated", "truncated") or number(self.success), f"{prefix}success",
                 self.success, "terminated, truncated, a number (a minimum return) or null")
        if self.plot_ylim is not None:
            need(len(self.plot_ylim) == 2 and self.plot_ylim[0] < self.plot_ylim[1], f"{prefix}plot_ylim",
                 self.plot_ylim, "[low, high] with low < high, or null")


@dataclass
class PrunerConfig:
    type: str = "median"  # median | successive_halving | none
    warmup_evaluations: int = 5  # periodic evaluations before any trial is pruned
    startup_trials: int = 3  # trials that run to the end before the median pruner prunes


@dataclass
class LoggerConfig(Checked):  # rlpipe/trackers.py; conf/logger/<name>.yaml
    name: str = "csv"
    # a TorchRL Logger to mirror metrics.csv to, one per member (null: metrics.csv alone); its
    # per-member keys (exp_name, log_dir; group, id where declared null) are filled (rlpipe/trackers.py)
    backend: Any = None
    requires: str | None = None  # the module the backend imports: a missing one is one line naming the extra
    # members beyond this many get no tracker run (one line says so); their metrics.csv is complete.
    # A tracker's UI slows with hundreds of runs, and W&B's free tier limits them.
    max_member_runs: int = setting(16, count(1))

    def rules(self, root: Any, prefix: str) -> None:
        if self.requires:
            try:
                importlib.import_module(self.requires)
            except ImportError:
                raise ConfigError(f"logger={self.name} needs {self.requires}, which is not installed: "
                                  f"pip install 'rlpipe[track]'") from None


@dataclass
class SearchConfig:
    """src/search.py's settings (rlpipe/search.py checks them)."""

    study_name: str = "search"
    dir: str | None = None  # default: outputs/searches/<study_name>
    n_trials: int = 20  # finished trials (complete or pruned) the search ends with
    n_jobs: int = 1  # trial processes at a time, sharing the study's journal
    objective: str = "mean"  # of the members' final returns: mean | iqm
    direction: str = "maximize"
    sampler_seed: int = 0  # TPE's
    resume: bool = False  # continue the study in `dir` (after a crash)
    backend: str = "optuna"  # optuna | ray
    ray_address: str | None = None
    pruner: PrunerConfig = field(default_factory=PrunerConfig)
    space: dict[str, Any] = field(default_factory=dict)  # config key -> {type, low, high, log} | {type, choices}


@dataclass
class Config(Checked):  # conf/config.yaml: the groups' defaults
    checked_first = ("env",)  # the algorithms' rules read env.num_envs
    seed: int = setting(0, count(0))  # member k's seed is seed + k
    num_seeds: int = setting(1, count(1))  # K independent agents in one process (outputs in seed_<s>/)
    device: str = "cpu"  # networks, loss, replay storage, torch-native envs (Gymnasium envs stay on the CPU)
    resume: str | None = None  # a run directory: continue it from its latest checkpoint (with its own config)
    # a fresh run that starts from a trained one's weights: a shipped agent's name (pretrained/) or a run's dir
    init_from: str | None = None
    # all: every network it trained (critics, Q-networks too) | policy: its policy alone
    init_from_parts: str = setting("all", one_of("all", "policy"))
    trainer: TrainerConfig = nested(TrainerConfig)
    algo: Any = MISSING
    env: Any = MISSING
    collector: Any = MISSING  # TorchRL collector arguments: passed through to it as they are
    logger: Any = MISSING
    search: SearchConfig | None = None  # src/search.py's (an experiment's search: block); training ignores it


def register() -> None:
    cs = ConfigStore.instance()
    cs.store(name="config_schema", node=Config)
    for name, spec in ALGORITHMS.items():  # algo/<name>_schema, named first in conf/algo/<name>.yaml
        cs.store(group="algo", name=f"{name}_schema", node=spec.config)
    cs.store(group="env", name="env_schema", node=EnvConfig)
    cs.store(group="logger", name="logger_schema", node=LoggerConfig)

"""The config classes that several algorithms share: what the trainer reads of every algorithm
(`AlgoConfig`), the off-policy algorithms' replay keys (`ReplayAlgoConfig`, and SAC's and TD3's
`ActorCriticReplayConfig`), and the actor and critic of A2C and PPO."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from omegaconf import II, MISSING

from rlpipe.settings import (
    ACTIVATION,
    HEAD_CELLS,
    LOSS,
    Checked,
    above,
    at_least,
    count,
    need,
    nullable,
    one_of,
    redefault,
    setting,
    within,
)


@dataclass
class AlgoConfig(Checked):
    """What the trainer reads of every algorithm; each algorithm's schema adds its own keys."""

    name: str = MISSING
    gamma: float = setting(0.99, within(0, 1, "(]"))  # discount
    lr_end_factor: float = setting(1.0, within(0, 1))  # learning rates decay linearly to lr * this (1: constant)
    max_grad_norm: float | None = setting(None, nullable(above(0)))  # gradient norm clipping; null: none


@dataclass
class ReplayAlgoConfig(AlgoConfig):
    """What the off-policy algorithms share (rlpipe/replay.py): collection per iteration, gradient
    steps per iteration, and the replay buffer's draws, size and random warm-up."""

    frames_per_batch: int = setting(4, count(1))  # env steps collected per iteration, a multiple of env.num_envs
    updates_per_batch: int = setting(1, count(1))  # gradient steps per iteration
    batch_size: int = 256  # transitions per gradient step, at most buffer_size (checked in `rules`)
    buffer_size: int = setting(100_000, count(1))  # per member; FIFO: the oldest transition is overwritten
    init_random_frames: int = setting(10_000, at_least(0))  # uniform random actions before training starts
    loss_function: str = setting("l2", LOSS)  # l2: squared TD error; smooth_l1: Huber
    n_steps: int = setting(1, count(1))  # n-step returns (NStepTransitions); 1: one-step TD targets

    def rules(self, root: Any, prefix: str) -> None:
        need(self.frames_per_batch % root.env.num_envs == 0, f"{prefix}frames_per_batch", self.frames_per_batch,
             f"a multiple of env.num_envs={root.env.num_envs}")
        need(1 <= self.batch_size <= self.buffer_size, f"{prefix}batch_size", self.batch_size,
             f"between 1 and {prefix}buffer_size={self.buffer_size}")
        if root.num_seeds > 1:
            per_member = self.frames_per_batch * int(root.collector.get("num_workers", 1))
            need(self.buffer_size % per_member == 0, f"{prefix}buffer_size", self.buffer_size,
                 f"a multiple of each member's frames per batch ({per_member}) with num_seeds > 1 "
                 f"(rlpipe.members.MemberSampler)")


@dataclass
class ActorCriticReplayConfig(ReplayAlgoConfig):
    """SAC's and TD3's shared keys, at SB3's defaults for both: one env step per copy and one gradient
    step per frame each iteration, a 1M buffer, 100 random frames first, Polyak targets."""

    frames_per_batch: int = redefault(ReplayAlgoConfig, "frames_per_batch", II("env.num_envs"))  # one step per copy
    updates_per_batch: int = redefault(ReplayAlgoConfig, "updates_per_batch", II(".frames_per_batch"))  # 1 per frame
    buffer_size: int = redefault(ReplayAlgoConfig, "buffer_size", 1_000_000)
    init_random_frames: int = redefault(ReplayAlgoConfig, "init_random_frames", 100)  # SB3's learning_starts
    tau: float = setting(0.005, within(0, 1, "(]"))  # soft target update per target step


@dataclass
class ActorConfig(Checked):
    network: str = setting("mlp", one_of("mlp", "lstm", "gru", allowed="one of mlp, lstm, gru"))  # lstm, gru: a
    # recurrent cell replaces the first hidden layer
    num_cells: list[int] = setting([128, 64, 32], HEAD_CELLS)  # hidden layer widths
    # normal (tanh mean, softplus scale) for continuous actions, categorical for discrete ones
    distribution: str = setting("auto", one_of("auto", "normal", "categorical"))
    min_scale: float = setting(1e-4, above(0))  # the Gaussian scale's floor
    lr: float = setting(5e-5, above(0))
    l2: float = setting(0.0, at_least(0))  # Keras-style l2 factor on the first layer's weights
    activation: str = setting("relu", ACTIVATION)
    # Gaussian scale: state (a softplus head) | parameter (state-independent, exp of a learned log: SB3's)
    scale: str = setting("state", one_of("state", "parameter"))
    log_scale_init: float = 0.0  # scale=parameter: the log-scale's start (SB3's log_std_init)

    def rules(self, root: Any, prefix: str) -> None:
        need(self.network == "mlp" or len(self.num_cells) > 0, f"{prefix}num_cells", self.num_cells,
             f"non-empty with {prefix}network={self.network} (its first width is the cell's)")


@dataclass
class CriticConfig(Checked):
    num_cells: list[int] = setting([128, 64], HEAD_CELLS)
    lr: float = setting(1e-2, above(0))
    l2: float = setting(0.0, at_least(0))
    activation: str = setting("relu", ACTIVATION)

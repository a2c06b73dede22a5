"""Every error the pipeline raises on purpose, in one place. Each is one line for the user: it names
the key, file or iteration at fault and what to do. The entry points map them to exit codes
(src/train.py); nothing here imports the rest of the package, so any module may import it.
"""

from __future__ import annotations


class ConfigError(ValueError):
    """A config value that cannot work; the message names the key and what is allowed."""


class AgentLoadError(ValueError):
    """A saved agent, checkpoint or config that cannot be loaded; the message says what is wrong."""


class TrainingDiverged(RuntimeError):
    """A non-finite loss or parameter; the message names the iteration and the value."""


class CollectorFailed(RuntimeError):
    """The collector stopped with an error (e.g. a worker died); the message names the last checkpoint."""


class TrainingStopped(RuntimeError):
    """The run's `on_evaluate` callback asked it to stop (e.g. a search pruned the trial): it stopped
    at that evaluation, after a checkpoint, without the final evaluation. `frames`: all members'."""

    def __init__(self, message: str, frames: int):
        super().__init__(message)
        self.frames = frames


class TrainingInterrupted(RuntimeError):
    """SIGINT or SIGTERM: a checkpoint was saved; the message says how to resume. The process exits
    with 128 + the signal's number (130, 143), as a shell reports a process the signal stopped."""

    def __init__(self, message: str, signum: int):
        super().__init__(message)
        self.signum = signum

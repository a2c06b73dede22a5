"""Hydra callbacks (registered under `hydra.callbacks` in conf/config.yaml)."""

from __future__ import annotations

import sys
from pathlib import Path

from hydra.experimental.callback import Callback
from omegaconf import DictConfig


def _ensure_writable(path: str, what: str) -> None:
    try:
        Path(path).mkdir(parents=True, exist_ok=True)
        probe = Path(path) / ".write_test"
        probe.touch()
        probe.unlink()
    except OSError as err:
        print(f"error: cannot write the {what} {path}: {err.strerror}", file=sys.stderr)
        sys.exit(1)


class OutputDirCheck(Callback):
    """Hydra creates the output directory before the task runs, and an uncreatable one ends in a
    traceback; this checks it first and stops with one line instead."""

    def on_run_start(self, config: DictConfig, **kwargs) -> None:
        _ensure_writable(config.hydra.run.dir, "run directory")

    def on_multirun_start(self, config: DictConfig, **kwargs) -> None:
        _ensure_writable(config.hydra.sweep.dir, "sweep directory")

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir

import rlpipe  # noqa: F401  (registers the config schemas)

ROOT = Path(__file__).resolve().parents[1]
CONF = ROOT / "conf"

# Small, fast settings for runs inside tests: no compile, few iterations, little evaluation.
SMALL = [
    "trainer.iterations=300", "trainer.eval_every=100", "trainer.log_every=50", "trainer.checkpoint_every=200",
    "trainer.eval_episodes=2", "trainer.final_eval_episodes=3", "trainer.validation_episodes=3",
    "trainer.compile=false",
    "trainer.progress_bar=false", "algo.init_random_frames=200", "algo.buffer_size=5000",
]


def compose_config(overrides: list[str] | None = None):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose("config", overrides=overrides or [])


def flatten(tree, prefix: str = "") -> dict:
    """Nested dicts, lists and tuples as one dict keyed by dotted paths ("algo.lr", "optimizer.state.0.step")."""
    out = {}
    for key, value in (tree.items() if isinstance(tree, dict) else enumerate(tree)):
        if isinstance(value, dict | list | tuple):
            out.update(flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def run_train(args: list[str], cwd: Path, timeout: int = 300):
    import subprocess

    env = dict(os.environ, PYTHONWARNINGS="ignore")
    return subprocess.run([sys.executable, str(ROOT / "src" / "train.py"), *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout)


@pytest.fixture(autouse=True)
def _one_thread():
    torch.set_num_threads(1)


class FailingCollector:
    """The configured collector, failing after two batches like a collector whose worker died."""

    def __init__(self, **kwargs):
        from rlpipe.collectors import make_collector

        self.inner = make_collector(**kwargs)

    def __iter__(self):
        for n, batch in enumerate(self.inner):
            if n == 2:
                raise RuntimeError("worker 1 died unexpectedly\nsecond line")
            yield batch

    def set_seed(self, seed):
        return self.inner.set_seed(seed)

    def shutdown(self):
        self.inner.shutdown()

"""The collector from `conf/collector/sync.yaml`: one TorchRL collector whose `num_workers` says
whether the env copies are stepped in this process or in worker processes.

TorchRL has the two as separate classes (and `Collector(num_collectors=1)` would still start a
worker process), so `collector.num_workers=N` needs this small switch to work from one config.
"""

from __future__ import annotations

from typing import Any

from torchrl.collectors import Collector, MultiSyncCollector


def make_collector(*, num_workers: int = 1, in_process: dict[str, Any], workers: dict[str, Any],
                   **kwargs) -> Collector | MultiSyncCollector:
    """num_workers=1: a `Collector` stepping the env in this process (with `in_process` options).
    More: a `MultiSyncCollector` of that many processes, each stepping its own env built by
    `create_env_fn` (a factory) with the trainer's current weights (with `workers` options); one
    batch stacks every worker's segment."""
    if num_workers == 1:
        return Collector(**kwargs, **in_process)
    return MultiSyncCollector(num_workers=num_workers, **kwargs, **workers)

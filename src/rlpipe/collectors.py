"""The collector from `conf/collector/sync.yaml`: one TorchRL collector whose `num_workers` says
whether the env copies are stepped in this process or in worker processes.

TorchRL has the two as separate classes (and `Collector(num_collectors=1)` would still start a
worker process), so `collector.num_workers=N` needs this small switch to work from one config.
"""

from __future__ import annotations

import os
from datetime import timedelta
from typing import Any

from torchrl.collectors import Collector, MultiSyncCollector

RAY_CONNECT_TIMEOUT_S = 600  # the Ray workers' time to join TorchRL's weight-sync store (make_ray_collector)


def make_collector(*, num_workers: int = 1, in_process: dict[str, Any], workers: dict[str, Any],
                   **kwargs) -> Collector | MultiSyncCollector:
    """num_workers=1: a `Collector` stepping the env in this process (with `in_process` options).
    More: a `MultiSyncCollector` of that many processes, each stepping the env built by its own
    factory in `create_env_fn` (a list) with the trainer's current weights (with `workers`
    options); one batch stacks every worker's segment."""
    if num_workers == 1:
        return Collector(**kwargs, **in_process)
    return MultiSyncCollector(num_workers=num_workers, **kwargs, **workers)


def make_ray_collector(*, num_workers: int, ray_address: str | None, num_cpus: int | None,
                       cpus_per_worker: float | None, worker_options: dict[str, Any], **kwargs):
    """`num_workers` Ray actors, each a TorchRL `Collector` stepping its own env copies, through
    TorchRL's `RayCollector` in sync mode: weights pushed to every worker after each batch, one
    batch stacks every worker's segment ([worker, env copy, time], as the local collectors).
    Starts a local Ray with `num_cpus` CPUs (default: this machine's), or joins the cluster at
    `ray_address` ("auto": the running one)."""
    from torchrl.collectors.distributed import RayCollector
    from torchrl.weight_update import _ray as ray_weight_sync

    # TorchRL waits a fixed 60 s for every worker to join the weight-sync store; on a loaded machine
    # starting the actors takes longer (measured: two Ray runs beside two other jobs on 2 cores failed
    # with "DistStoreError: wait timeout after 60000ms"). TorchRL has no option for it.
    ray_weight_sync._DIST_TIMEOUT = max(ray_weight_sync._DIST_TIMEOUT, timedelta(seconds=RAY_CONNECT_TIMEOUT_S))
    if ray_address:
        init = {"address": ray_address}
        per_worker = cpus_per_worker or 1.0
    else:
        cpus = num_cpus or os.cpu_count() or 1
        init = {"num_cpus": cpus, "include_dashboard": False}  # no web dashboard for a local, one-run Ray
        # Ray schedules an actor only where its CPU request fits: more workers than CPUs must share
        # them, or the extra workers wait forever (measured here: 4 workers on 2 CPUs hung).
        per_worker = cpus_per_worker or min(1.0, cpus / num_workers)
    collector = RayCollector(sync=True, num_collectors=num_workers, update_after_each_batch=True, ray_init_config=init,
                             remote_configs={"num_cpus": per_worker}, collector_kwargs=worker_options, **kwargs)
    collector.update_policy_weights_(kwargs["policy"])  # registers the trainer's policy as the weights' source
    return collector

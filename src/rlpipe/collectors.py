"""The collector from `conf/collector/sync.yaml`: one TorchRL collector whose `num_workers` says
whether the env copies are stepped in this process or in worker processes.

TorchRL has the two as separate classes (and `Collector(num_collectors=1)` would still start a
worker process), so `collector.num_workers=N` needs this small switch to work from one config.
"""

from __future__ import annotations

import logging
import os
import sys
from datetime import timedelta
from typing import Any

from torchrl.collectors import Collector, MultiSyncCollector

from rlpipe.errors import CollectorFailed

RAY_CONNECT_TIMEOUT_S = 600  # the Ray workers' time to join TorchRL's weight-sync store (make_ray_collector)

# ray.init's switches for a quiet console (TorchRL passes `ray_init_config` to ray.init as it is). Every actor
# prints ":actor_name:" + its repr, for the "(name pid=...)" prefix of its log lines, and a TorchRL Collector's
# repr is its whole env and policy (~35 lines); `log_to_driver` forwards every actor's stdout and stderr to
# the driver's console (every worker's reprs, and the dead worker's partner's again when one died). Off, they
# stay in Ray's session logs (named by the start-up line), and a worker's error still reaches the run as the
# exception its batch raises. WARNING: no INFO lines from the driver's "ray" logger ("Started a local Ray
# instance.", Tune's "Wrote the latest version of ...").
RAY_QUIET_INIT = {"log_to_driver": False, "logging_level": logging.WARNING}


class _ToHandlers(logging.Handler):
    """Hands records to other handlers, which format them. A handler of its own for the "ray" logger:
    ray.init sets the formatter of that logger's handlers, and so would set train.log's."""

    def __init__(self, handlers: list[logging.Handler]):
        super().__init__()
        self.handlers = handlers

    def emit(self, record: logging.LogRecord) -> None:
        for handler in self.handlers:
            handler.handle(record)


def quiet_ray_driver() -> None:
    """Keeps what Ray's driver itself prints off the console, after `RAY_QUIET_INIT`'s switches.
    - The "ray" logger gets a console handler at `import ray`: its records go to the run's log file
      (Hydra's file handlers, train.log) instead, where there is one.
    - The driver prints the cluster's error messages ("(raylet) A worker died or was killed ...", 600
      characters) whatever `log_to_driver` says; a lost worker's run then ends in that and the
      "collector failed: ..." line. Ray has no option for it; `_worker_logs_enabled` is the flag its
      debugger (ray.util.rpdb) turns off for the same reason. Ray's session logs keep the messages."""
    import ray  # noqa: F401  (sets up the "ray" logger)
    from ray._private import worker as ray_worker

    files = [h for h in logging.getLogger().handlers if isinstance(h, logging.FileHandler)]
    if files:
        logging.getLogger("ray").handlers[:] = [_ToHandlers(files)]
    if hasattr(ray_worker, "_worker_logs_enabled"):
        ray_worker._worker_logs_enabled = False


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

    # TorchRL waits a fixed time (`_DIST_TIMEOUT`) for every worker to join the weight-sync store; on a
    # loaded machine starting the actors takes longer, and the run fails with "DistStoreError: wait
    # timeout". TorchRL has no option for it.
    ray_weight_sync._DIST_TIMEOUT = max(ray_weight_sync._DIST_TIMEOUT, timedelta(seconds=RAY_CONNECT_TIMEOUT_S))
    if ray_address:
        init = {"address": ray_address}
        per_worker = cpus_per_worker or 1.0
    else:
        cpus = num_cpus or os.cpu_count() or 1
        init = {"num_cpus": cpus, "include_dashboard": False}  # no web dashboard for a local, one-run Ray
        # Ray schedules an actor only where its CPU request fits: more workers than CPUs must share
        # them, or the extra workers wait forever (a run with more workers than CPUs hung).
        per_worker = cpus_per_worker or min(1.0, cpus / num_workers)
    quiet_ray_driver()
    init.update(RAY_QUIET_INIT)
    collector = RayCollector(sync=True, num_collectors=num_workers, update_after_each_batch=True, ray_init_config=init,
                             remote_configs={"num_cpus": per_worker}, collector_kwargs=worker_options, **kwargs)
    collector.update_policy_weights_(kwargs["policy"])  # registers the trainer's policy as the weights' source
    _say_started(num_workers, cluster=bool(ray_address))
    return collector


def _say_started(num_workers: int, cluster: bool) -> None:
    """One console line (and train.log's) for the Ray start-up, naming where the workers' output went."""
    import ray

    from rlpipe.run_outputs import RUN_LOG

    context = ray.get_runtime_context()
    logs = os.path.join(context.get_temp_dir(), context.get_session_name(), "logs")
    where = f"{logs} on their nodes" if cluster else logs
    message = f"ray: {num_workers} env workers started on {context.gcs_address} (their output: {where})"
    print(message, file=sys.stderr)
    RUN_LOG.info(message)


def collector_batches(collector, where):
    """The collector's batches; a collector that fails (a worker process or Ray actor that died)
    becomes one `CollectorFailed` naming the iteration and the last good checkpoint."""
    batches = iter(collector)
    while True:
        try:
            batch = next(batches)
        except StopIteration:
            return
        except Exception as err:
            iteration, checkpoint = where()
            reason = str(err).strip().splitlines()[0] if str(err).strip() else ""
            raise CollectorFailed(f"the collector failed after iteration {iteration} ({type(err).__name__}: "
                                  f"{reason}); the last good checkpoint is {checkpoint}") from err
        yield batch

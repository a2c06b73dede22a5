"""Experiment trackers: one tracker run per member (`logger=tensorboard|wandb|mlflow`), grouped under
the run. metrics.csv stays the record every tool here reads; a tracker mirrors it.

- TensorBoard and W&B are TorchRL's loggers. W&B's gets one addition, `log_video_file`: TorchRL's
  `log_video` takes a frames tensor and needs moviepy, while the run has already written an MP4.
- MLflow is our own `MlflowLogger` on `MlflowClient` with explicit run ids: TorchRL's `MLFlowLogger`
  uses MLflow's active-run API, which holds one run per process, not one per member.
- What a tracker gets: the resolved config (flattened), every metrics.csv column at step = frames
  (the member's own, metrics.csv's `frames`), the trainer's MP4s (`trainer.video_every`) and, at the
  end, the summary's test returns.
- `resume=` logs on into the same tracker runs: each member's Logger state (its run id) is in the
  checkpoint. Rows logged after that checkpoint and before the stop are sent again when the
  iterations are re-run; resume is exact, so they repeat the same values at the same steps.
- The trainer fills the per-member keys a backend's config leaves out or null: `exp_name`
  (<group>/seed_<s>) and `log_dir` (the member's directory), and where the config declares them
  (null), `group` (the run directory) and `id` (the resumed tracker run's).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from hydra.utils import instantiate
from omegaconf import DictConfig
from torchrl.record.loggers import Logger
from torchrl.record.loggers import WandbLogger as TorchRLWandbLogger

RUN_LOG = logging.getLogger("rlpipe.run")
ALWAYS_FILLED = ("exp_name", "log_dir")  # every TorchRL Logger takes these; `group`, `id` where declared


def open_trackers(logger_cfg: DictConfig, run_dir: Path, seeds: list[int], member_dirs: list[Path],
                  config: dict, saved: list[dict | None] | None) -> list[Logger | None]:
    """Each member's tracker (None: no backend, or beyond `logger.max_member_runs`). `saved`: the
    checkpoint's Logger states (a resumed run logs on into the same tracker runs)."""
    if not logger_cfg.get("backend"):
        return [None] * len(seeds)
    cap = logger_cfg.get("max_member_runs")
    tracked = len(seeds) if cap is None else min(cap, len(seeds))
    if tracked < len(seeds):
        RUN_LOG.info(f"logger={logger_cfg.name}: tracker runs for the first {tracked} of {len(seeds)} members "
                     f"(logger.max_member_runs); every member's metrics.csv has all of its rows")
    group = _group_name(run_dir)
    loggers: list[Logger | None] = []
    for k, (seed, directory) in enumerate(zip(seeds, member_dirs, strict=True)):
        if k >= tracked:
            loggers.append(None)
            continue
        state = saved[k] if saved is not None and k < len(saved) else None
        fill = {"exp_name": f"{group}/seed_{seed}", "log_dir": str(directory), "group": group,
                "id": (state or {}).get("local", {}).get("id")}
        backend = logger_cfg.backend
        logger = instantiate(backend, **{key: value for key, value in fill.items() if backend.get(key) is None and (
            key in backend or key in ALWAYS_FILLED)})
        if state is not None:
            logger.load_state_dict(state)
        else:
            logger.log_hparams(flatten({**config, "member_seed": seed}))
        loggers.append(logger)
    return loggers


def _group_name(run_dir: Path) -> str:
    """The run directory, relative to the working directory where it lies under it."""
    try:
        return str(run_dir.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(run_dir)


def flatten(config: Mapping, prefix: str = "") -> dict[str, Any]:
    """{"algo": {"lr": 1e-3}} -> {"algo.lr": 1e-3}; lists and None become strings (what every
    tracker's hyperparameter table takes)."""
    out: dict[str, Any] = {}
    for key, value in config.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten(value, f"{name}."))
        else:
            out[name] = value if isinstance(value, (bool, int, float, str)) else str(value)
    return out


def log_video(logger: Logger | None, path: Path, step: int) -> None:
    """An MP4 the run wrote, to trackers that hold media (TensorBoard's copy stays in the run dir)."""
    if logger is not None and hasattr(logger, "log_video_file"):
        logger.log_video_file(path, step)


def close(loggers: list[Logger | None], failed: bool) -> None:
    """Ends every member's tracker run (marked failed where the tracker has that), then the group's."""
    live = [logger for logger in loggers if logger is not None]
    for logger in live:
        if failed and hasattr(logger, "finish_failed"):
            logger.finish_failed()
        else:
            logger.close()
    if live and hasattr(live[0], "finish_group"):
        live[0].finish_group(failed)


class WandbLogger(TorchRLWandbLogger):
    """TorchRL's W&B logger, plus MP4 files as W&B videos (wandb.Video reads a path without moviepy)."""

    def log_video_file(self, path: Path, step: int) -> None:
        import wandb

        self.log_metrics({"video": wandb.Video(str(path), format="mp4")}, step=step)

    def finish_failed(self) -> None:
        self.experiment.finish(exit_code=1)
        self._service_shutdown = True


class MlflowLogger(Logger):
    """One MLflow run per member through `MlflowClient` and explicit run ids, as children of one
    parent run per run directory (MLflow's nested runs). The store is a sqlite URI: MLflow 3 dropped
    the file store that TorchRL's `get_logger("mlflow")` builds by default. Artifacts (config, videos)
    go to `artifact_location`, created beside the store unless given."""

    def __init__(self, exp_name: str, log_dir: str, tracking_uri: str, experiment: str = "rlpipe",
                 artifact_location: str | None = None, group: str | None = None, id: str | None = None) -> None:
        self.tracking_uri = _absolute_sqlite(tracking_uri)
        self.experiment_name, self.artifact_location = experiment, artifact_location
        self.group, self.id, self.parent_id = group, id, None
        super().__init__(exp_name=exp_name, log_dir=log_dir)

    def _create_experiment(self):
        from mlflow import MlflowClient

        client = MlflowClient(tracking_uri=self.tracking_uri)
        found = client.get_experiment_by_name(self.experiment_name)
        if found is not None:
            self.experiment_id = found.experiment_id
        else:
            location = self.artifact_location or _beside_store(self.tracking_uri, "mlartifacts")
            self.experiment_id = client.create_experiment(self.experiment_name, artifact_location=location)
        if self.id is not None:  # resumed: the same run goes on
            client.update_run(self.id, status="RUNNING")
            self.parent_id = client.get_run(self.id).data.tags.get("mlflow.parentRunId")
            if self.parent_id is not None:
                client.update_run(self.parent_id, status="RUNNING")
        else:
            tags = {"rlpipe.member_dir": str(self.log_dir)}
            if self.group is not None:
                tags["mlflow.parentRunId"] = self.parent_id = self._parent_run(client)
            self.id = client.create_run(self.experiment_id, run_name=self.exp_name, tags=tags).info.run_id
        return client

    def _parent_run(self, client) -> str:
        """The run directory's parent run: found by its tag (other members, a resumed run), else made."""
        tag = self.group.replace("'", "")
        found = client.search_runs([self.experiment_id], filter_string=f"tags.`rlpipe.group` = '{tag}'",
                                   max_results=1)
        if found:
            return found[0].info.run_id
        return client.create_run(self.experiment_id, run_name=self.group, tags={"rlpipe.group": tag}).info.run_id

    def log_scalar(self, name: str, value: float, step: int | None = None) -> None:
        self.log_metrics({name: value}, step=step)

    def log_metrics(self, metrics: Mapping[str, Any], step: int | None = None, **_) -> dict[str, Any]:
        from mlflow.entities import Metric

        now = int(time.time() * 1000)
        self.experiment.log_batch(self.id, metrics=[Metric(k, float(v), now, step or 0) for k, v in metrics.items()])
        return dict(metrics)

    def log_hparams(self, cfg: Mapping[str, Any]) -> None:
        from mlflow.entities import Param

        params = [Param(k, str(v)[:6000]) for k, v in cfg.items()]  # MLflow's limits: 6000 chars, 100 a batch
        for i in range(0, len(params), 100):
            self.experiment.log_batch(self.id, params=params[i:i + 100])
        self.experiment.log_dict(self.id, dict(cfg), "config.json")

    def log_video_file(self, path: Path, step: int) -> None:
        self.experiment.log_artifact(self.id, str(path), artifact_path=f"videos/step_{step:010d}")

    def log_video(self, name: str, video, step: int | None = None, **kwargs) -> None:
        raise NotImplementedError("MlflowLogger logs the MP4 files a run writes: log_video_file")

    def log_histogram(self, name: str, data, **kwargs) -> None:
        raise NotImplementedError("MlflowLogger logs scalars, the config and videos")

    def _checkpoint_state(self) -> dict[str, Any]:
        return {"id": self.id}

    def shutdown(self, timeout: float | None = None) -> None:
        self._end("FINISHED")

    def finish_failed(self) -> None:
        self._end("FAILED")

    def finish_group(self, failed: bool) -> None:
        if self.parent_id is not None:
            self.experiment.set_terminated(self.parent_id, status="FAILED" if failed else "FINISHED")

    def _end(self, status: str) -> None:
        if not self._service_shutdown:
            self.experiment.set_terminated(self.id, status=status)
            self._service_shutdown = True

    def __repr__(self) -> str:
        return f"MlflowLogger(run {self.id} in {self.tracking_uri})"


def _absolute_sqlite(uri: str) -> str:
    """sqlite:///relative.db resolved against the working directory now (a later chdir moves nothing)."""
    prefix = "sqlite:///"
    if uri.startswith(prefix) and not uri.startswith(prefix + "/"):
        path = Path(uri[len(prefix):]).resolve()
        path.parent.mkdir(parents=True, exist_ok=True)
        return prefix + str(path)
    return uri


def _beside_store(uri: str, name: str) -> str | None:
    if uri.startswith("sqlite:///"):
        return (Path(uri[len("sqlite:///"):]).parent / name).resolve().as_uri()
    return None  # a tracking server: its own artifact root


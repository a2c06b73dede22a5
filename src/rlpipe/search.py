"""Hyperparameter searches (`src/search.py`): Optuna studies in a journal file under the search's
directory, trials that train `num_seeds` members in one process and score their mean or IQM, a
pruner fed by every periodic evaluation, parallel trial processes sharing the study, and a resume
that keeps finished trials. `search.backend=ray` runs the same space and objective as Ray Tune
trials (Optuna's sampler, ASHA).

The space is YAML next to the experiment (`search.space`): one entry per config key, nested as the
config is (`algo: {lr: ...}`, so `search.space.algo.lr.low=...` overrides it) or by dotted name
(`algo.lr: ...`): `{type: float|int, low, high, log}` or `{type: categorical, choices: [...]}`.
"""

from __future__ import annotations

import csv
import json
import multiprocessing
import signal
import sys
from pathlib import Path
from typing import Any

import numpy as np
import optuna
from omegaconf import DictConfig, OmegaConf

from rlpipe.errors import ConfigError, TrainingInterrupted, TrainingStopped
from rlpipe.statistics import iqm

STUDY_FILE = "study.journal"


def aggregate(values: list[float], how: str) -> float:
    """A trial's objective from its members' returns: their IQM (rlpipe.statistics) or their mean."""
    return float(iqm(values)) if how == "iqm" else float(np.mean(values))


def flat_space(space) -> dict[str, dict]:
    """`search.space` as {dotted config key: spec}: a mapping without `type` nests further keys."""
    space = OmegaConf.to_container(space) if OmegaConf.is_config(space) else space
    out = {}
    for key, value in space.items():
        if isinstance(value, dict) and "type" not in value:
            out.update({f"{key}.{k}": v for k, v in flat_space(value).items()})
        else:
            out[key] = value
    return out


def check_search(cfg: DictConfig) -> None:
    """Each bad setting is one ConfigError line: a parameter the config does not have, an empty
    range, an unknown pruner, objective or backend. (Unknown and mistyped search keys are Hydra's:
    `search:` is the typed `schema.SearchConfig`.)"""
    s = cfg.search
    if s is None:
        raise ConfigError("this config has no search: block (use an experiment with one, e.g. "
                          "experiment=mountaincar_dqn_optuna)")
    for key, allowed in (("objective", ("mean", "iqm")), ("direction", ("maximize", "minimize")),
                         ("backend", ("optuna", "ray"))):
        if s[key] not in allowed:
            raise ConfigError(f"search.{key}={s[key]} is not one of {', '.join(allowed)}")
    if s.pruner.type not in ("median", "successive_halving", "none"):
        raise ConfigError(f"search.pruner.type={s.pruner.type} is not one of median, successive_halving, none")
    for key in ("n_trials", "n_jobs"):
        if s[key] < 1:
            raise ConfigError(f"search.{key}={s[key]} must be an integer >= 1")
    if not s.space:
        raise ConfigError("search.space is empty: name at least one parameter")
    for name, spec in flat_space(s.space).items():
        spec = OmegaConf.create(spec) if isinstance(spec, dict) else OmegaConf.create({"type": spec})
        parent, _, leaf = name.rpartition(".")
        node = OmegaConf.select(cfg, parent) if parent else cfg
        if node is None or not OmegaConf.is_dict(node) or leaf not in node or name.startswith(("search.", "hydra.")):
            raise ConfigError(f"search.space: {name} is not a key of this config")
        kind = spec.get("type")
        if kind in ("float", "int"):
            if "low" not in spec or "high" not in spec or not spec.low < spec.high:
                raise ConfigError(f"search.space.{name}: the range [{spec.get('low')}, {spec.get('high')}] "
                                  f"is empty (needs low < high)")
            if spec.get("log", False) and spec.low <= 0:
                raise ConfigError(f"search.space.{name}: a log range needs low > 0, not {spec.low}")
        elif kind == "categorical":
            if not spec.get("choices"):
                raise ConfigError(f"search.space.{name}: categorical needs a non-empty choices list")
        else:
            raise ConfigError(f"search.space.{name}: type={kind} is not one of float, int, categorical")


def suggest(trial: optuna.Trial, space: dict[str, Any]) -> dict[str, Any]:
    params = {}
    for name, spec in space.items():
        if spec["type"] == "float":
            params[name] = trial.suggest_float(name, spec["low"], spec["high"], log=spec.get("log", False))
        elif spec["type"] == "int":
            params[name] = trial.suggest_int(name, spec["low"], spec["high"], log=spec.get("log", False))
        else:
            params[name] = trial.suggest_categorical(name, list(spec["choices"]))
    return params


def distributions(space: dict[str, Any]) -> dict[str, optuna.distributions.BaseDistribution]:
    """The space as Optuna distributions (Ray Tune's OptunaSearch takes them as they are)."""
    out = {}
    for name, spec in space.items():
        if spec["type"] == "float":
            out[name] = optuna.distributions.FloatDistribution(spec["low"], spec["high"], log=spec.get("log", False))
        elif spec["type"] == "int":
            out[name] = optuna.distributions.IntDistribution(spec["low"], spec["high"], log=spec.get("log", False))
        else:
            out[name] = optuna.distributions.CategoricalDistribution(list(spec["choices"]))
    return out


def trial_config(cfg: DictConfig, params: dict[str, Any]) -> DictConfig:
    trial = cfg.copy()
    for name, value in params.items():
        OmegaConf.update(trial, name, value, merge=False)
    trial.trainer.progress_bar = False
    return trial


def train_trial(cfg: DictConfig, params: dict[str, Any], run_dir: Path, report) -> tuple[float, dict]:
    """Trains one trial's config; `report(iteration, value)` gets each periodic evaluation's
    objective and returns true to stop (prune) the run. Returns (objective, summary)."""
    from rlpipe.trainer import train

    how = cfg.search.objective
    summary = train(trial_config(cfg, params), run_dir,
                    on_evaluate=lambda iteration, means: report(iteration, aggregate(means, how)))
    finals = list(summary["members"].values()) if "members" in summary else [summary["final_return_mean"]]
    return aggregate(finals, how), summary


def make_pruner(s: DictConfig, eval_every: int) -> optuna.pruners.BasePruner:
    p = s.pruner
    warmup = p.warmup_evaluations * eval_every  # in iterations: what trials report as steps
    kind = p.type
    if kind == "median":
        return optuna.pruners.MedianPruner(n_startup_trials=p.startup_trials, n_warmup_steps=warmup)
    if kind == "successive_halving":
        return optuna.pruners.SuccessiveHalvingPruner(min_resource=max(1, warmup), reduction_factor=3)
    return optuna.pruners.NopPruner()


def open_study(cfg: DictConfig, directory: Path, worker: int = 0) -> optuna.Study:
    """The shared study, with this trial process's own sampler. Its seed is `search.sampler_seed` for
    the first process of a new search; other processes, and processes joining a study that already
    has trials (a resumed search), get their own: with one seed, every process would draw the same
    parameters (TPE's random start-up draws come from its seeded RNG, not from the shared study)."""
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    s = cfg.search
    storage = JournalStorage(JournalFileBackend(str(directory / STUDY_FILE)))

    study = optuna.create_study(study_name=s.study_name, storage=storage, load_if_exists=True,
                                direction=s.direction, sampler=optuna.samplers.TPESampler(seed=s.sampler_seed),
                                pruner=make_pruner(s, int(cfg.trainer.eval_every)))
    existing = len(study.get_trials(deepcopy=False))
    if worker > 0 or existing > 0:
        seed = np.random.SeedSequence([s.sampler_seed, worker, existing]).generate_state(1)[0]
        study.sampler = optuna.samplers.TPESampler(seed=int(seed))
    return study


def finished(study: optuna.Study) -> int:
    states = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)
    return len(study.get_trials(deepcopy=False, states=states))


def objective_fn(cfg: DictConfig, directory: Path):
    def objective(trial: optuna.Trial) -> float:
        params = suggest(trial, flat_space(cfg.search.space))

        def report(iteration: int, value: float) -> bool:
            trial.report(value, iteration)
            trial.set_user_attr("iterations", iteration)
            return trial.should_prune()

        run_dir = directory / "trials" / f"{trial.number:04d}"
        try:
            value, summary = train_trial(cfg, params, run_dir, report)
        except TrainingStopped as err:
            trial.set_user_attr("frames", err.frames)
            raise optuna.TrialPruned(str(err)) from None
        except TrainingInterrupted:  # Ctrl-C, SIGTERM: Optuna marks it failed; a resume runs it again
            trial.set_user_attr("interrupted", True)
            optuna.logging.set_verbosity(optuna.logging.ERROR)  # not a traceback per trial: the search says it
            raise
        trial.set_user_attr("frames", summary["frames"])
        trial.set_user_attr("run_dir", str(run_dir.relative_to(directory)))
        return value

    return objective


def _worker(cfg_container: dict, directory: str, worker: int = 0, worker_process: bool = False) -> None:
    """One trial process: takes trials from the shared study until it holds n_trials finished ones."""
    import torch

    from rlpipe import quiet_third_party

    quiet_third_party()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    cfg = OmegaConf.create(cfg_container)
    torch.set_num_threads(int(cfg.trainer.torch_threads))
    study = open_study(cfg, Path(directory), worker)
    states = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)
    callback = optuna.study.MaxTrialsCallback(int(cfg.search.n_trials), states=states)
    try:
        while finished(study) < int(cfg.search.n_trials):
            study.optimize(objective_fn(cfg, Path(directory)), n_trials=1, callbacks=[callback])
    except TrainingInterrupted as err:
        if worker_process:  # one line, not a traceback per trial process
            sys.exit(128 + err.signum)
        raise


def requeue_interrupted(study: optuna.Study) -> int:
    """Trials a stopped search did not finish, queued to run again with their parameters: those left
    RUNNING by a kill (marked failed first) and those an interrupt (SIGINT, SIGTERM) failed."""
    stale = study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,))
    for trial in stale:
        study.tell(trial.number, state=optuna.trial.TrialState.FAIL)
    requeued = {t.user_attrs["requeued_from"] for t in study.get_trials(deepcopy=False)
                if "requeued_from" in t.user_attrs}
    stale += [t for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.FAIL,))
              if t.user_attrs.get("interrupted") and t.number not in requeued]
    queued = []
    for trial in stale:
        if trial.params not in queued:  # two processes that ran the same parameters: once again is enough
            study.enqueue_trial(trial.params, user_attrs={"requeued_from": trial.number})
            queued.append(trial.params)
    return len(queued)


def search_dir(cfg: DictConfig) -> Path:
    s = cfg.search
    return Path(s.dir) if s.dir else Path("outputs") / "searches" / s.study_name


def prepare(cfg: DictConfig) -> Path:
    """The search directory, checked: a new search refuses a directory holding one (resume=true
    continues it); an unwritable one is one line."""
    directory = search_dir(cfg)
    journal = directory / STUDY_FILE
    if journal.exists() and not cfg.search.resume:
        raise ConfigError(f"{directory} already holds a search: continue it with search.resume=true, or give "
                          f"this one another search.study_name or search.dir")
    if cfg.search.resume and not journal.exists():
        raise ConfigError(f"search.resume=true: {journal} does not exist (no search to continue there)")
    try:
        directory.mkdir(parents=True, exist_ok=True)
        probe = directory / ".write_probe"
        probe.write_text("")
        probe.unlink()
    except OSError as err:
        raise ConfigError(f"cannot write the search's storage in {directory}: {err.strerror}") from None
    (directory / "search_config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
    return directory


def run_optuna(cfg: DictConfig, directory: Path) -> optuna.Study:
    study = open_study(cfg, directory)
    if cfg.search.resume:
        requeued = requeue_interrupted(study)
        print(f"resuming {directory}: {finished(study)} finished trials kept, {requeued} interrupted ones "
              f"queued again", file=sys.stderr)
    container = OmegaConf.to_container(cfg, resolve=True)
    jobs = cfg.search.n_jobs
    if jobs == 1:
        _worker(container, str(directory))
    else:  # processes, not threads: each trial process trains on its own core
        ctx = multiprocessing.get_context("spawn")
        workers = [ctx.Process(target=_worker, args=(container, str(directory), w, True)) for w in range(jobs)]
        for w in workers:
            w.start()

        def stop_workers(signum, frame):  # a SIGTERM to this process alone would leave them training
            for w in workers:
                if w.is_alive():
                    w.terminate()  # SIGTERM: each checkpoints its trial and stops
            for w in workers:
                w.join()
            raise TrainingInterrupted("the search was stopped", signum)

        previous = signal.signal(signal.SIGTERM, stop_workers)
        try:
            for w in workers:
                w.join()
        finally:
            signal.signal(signal.SIGTERM, previous)
        failed = [w.exitcode for w in workers if w.exitcode != 0]
        if failed:
            raise RuntimeError(f"{len(failed)} of {jobs} trial processes failed (exit codes {failed}); the "
                               f"finished trials are in {directory / STUDY_FILE}: continue with search.resume=true")
    return open_study(cfg, directory)


def write_best_config(directory: Path, cfg: DictConfig, params: dict[str, Any], value: float, trial) -> None:
    """The best parameters as a config file to copy into conf/tuned/ (nested keys, Hydra's
    `_global_` package)."""
    nested: dict = {}
    for name, v in params.items():
        node = nested
        *parents, leaf = name.split(".")
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = v
    header = (f"# @package _global_\n# Best of search {cfg.search.study_name} (trial {trial}, objective "
              f"{cfg.search.objective} = {value:.2f} over {cfg.num_seeds} seeds).\n"
              f"# Copy into conf/tuned/<algo>_<env>.yaml, then re-run it on fresh seeds.\n")
    (directory / "best_config.yaml").write_text(header + OmegaConf.to_yaml(OmegaConf.create(nested)))


def write_results(study: optuna.Study, cfg: DictConfig, directory: Path) -> dict:
    """trials.csv, best_config.yaml (ready for conf/tuned/), importances.json, history.png and
    parallel_coordinate.png."""
    import matplotlib

    matplotlib.use("Agg")
    import warnings

    import matplotlib.pyplot as plt
    from optuna.visualization import matplotlib as vis

    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)  # the plots' "experimental"

    trials = study.get_trials(deepcopy=False)
    names = list(flat_space(cfg.search.space))
    with open(directory / "trials.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["number", "state", "value", "frames", "last_iteration", *names])
        for t in trials:
            writer.writerow([t.number, t.state.name, "" if t.value is None else t.value, t.user_attrs.get("frames", ""),
                             t.user_attrs.get("iterations", ""), *[t.params.get(n, "") for n in names]])
    complete = [t for t in trials if t.state == optuna.trial.TrialState.COMPLETE]
    result = {"trials": len(trials), "complete": len(complete),
              "pruned": sum(t.state == optuna.trial.TrialState.PRUNED for t in trials),
              "frames": sum(int(t.user_attrs.get("frames", 0)) for t in trials)}
    if not complete:
        return result
    best = study.best_trial
    write_best_config(directory, cfg, best.params, best.value, best.number)
    result.update(best_trial=best.number, best_value=best.value, best_params=best.params)
    if len(complete) >= 2 and len(names) >= 1:
        try:
            importances = optuna.importance.get_param_importances(study)
        except (RuntimeError, ValueError) as err:  # e.g. every complete trial with the same value
            importances = {"unavailable": str(err)}
        (directory / "importances.json").write_text(json.dumps(importances, indent=1))
        result["importances"] = importances
    for plot, filename in ((vis.plot_optimization_history, "history.png"),
                           (vis.plot_parallel_coordinate, "parallel_coordinate.png")):
        ax = plot(study)
        fig = (ax if not hasattr(ax, "__len__") else ax[0]).figure
        fig.set_size_inches(9, 5)
        fig.tight_layout()
        fig.savefig(directory / filename, dpi=90)
        plt.close(fig)
    (directory / "result.json").write_text(json.dumps(result, indent=1, default=str))
    return result


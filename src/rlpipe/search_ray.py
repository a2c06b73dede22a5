"""`search.backend=ray`: the same space and objective as Ray Tune trials, Optuna's TPE sampler
choosing them (Ray's `OptunaSearch`) and ASHA stopping the weak ones at their evaluations, on a
local Ray or the cluster at `search.ray_address`. Ray keeps its own experiment state under
`<search.dir>/ray`; each trial's run directory is `<search.dir>/trials/<trial id>`."""

from __future__ import annotations

import json
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from rlpipe.collectors import RAY_QUIET_INIT, quiet_ray_driver
from rlpipe.search import distributions, flat_space, train_trial, write_best_config


def _trainable(config: dict, cfg_container: dict, directory: str) -> None:
    import torch
    from ray import tune

    from rlpipe import quiet_third_party

    quiet_third_party()
    cfg = OmegaConf.create(cfg_container)
    torch.set_num_threads(int(cfg.trainer.torch_threads))
    trial_id = tune.get_context().get_trial_id()

    def report(iteration: int, value: float) -> bool:
        # ASHA ends a stopped trial at this call: the run stops at this evaluation.
        tune.report({"objective": value, "iteration": iteration})
        return False

    value, summary = train_trial(cfg, config, Path(directory) / "trials" / trial_id, report)
    # One past the last evaluation: ASHA's max_t, so no periodic evaluation reaches it and stops a
    # trial that is about to finish.
    tune.report({"objective": value, "iteration": int(cfg.trainer.iterations) + 1, "final": True,
                 "frames": summary["frames"]})


def run_ray(cfg: DictConfig, directory: Path) -> dict:
    import ray
    from ray import tune
    from ray.tune.schedulers import ASHAScheduler
    from ray.tune.search.optuna import OptunaSearch

    s = cfg.search
    quiet_ray_driver()  # as the Ray collector's driver (rlpipe/collectors.py): trials' output stays in Ray's logs
    ray.init(address=s.ray_address, ignore_reinit_error=True, include_dashboard=False, **RAY_QUIET_INIT)
    mode = "max" if s.direction == "maximize" else "min"
    space = distributions(flat_space(s.space))
    iterations = int(cfg.trainer.iterations)
    warmup = s.pruner.warmup_evaluations * cfg.trainer.eval_every
    scheduler = None if s.pruner.type == "none" else ASHAScheduler(
        time_attr="iteration", max_t=iterations + 1, grace_period=max(1, min(warmup, iterations)), reduction_factor=3)
    trainable = tune.with_parameters(_trainable, cfg_container=OmegaConf.to_container(cfg, resolve=True),
                                     directory=str(directory.resolve()))
    trainable = tune.with_resources(trainable, {"cpu": int(cfg.trainer.torch_threads)})
    storage = str((directory / "ray").resolve())
    if s.resume and tune.Tuner.can_restore(f"{storage}/{s.study_name}"):
        tuner = tune.Tuner.restore(f"{storage}/{s.study_name}", trainable, resume_errored=True)
    else:
        tuner = tune.Tuner(
            trainable,
            tune_config=tune.TuneConfig(metric="objective", mode=mode, num_samples=int(s.n_trials),
                                        max_concurrent_trials=s.n_jobs, scheduler=scheduler,
                                        search_alg=OptunaSearch(space=space, metric="objective", mode=mode,
                                                                seed=s.sampler_seed)),
            run_config=tune.RunConfig(name=s.study_name, storage_path=storage, verbose=0))
    results = tuner.fit()
    rows = []
    for r in results:
        m = r.metrics or {}
        rows.append({"trial": m.get("trial_id"), "objective": m.get("objective"), "iteration": m.get("iteration"),
                     "complete": bool(m.get("final")), "frames": m.get("frames"),
                     "params": {k: r.config[k] for k in space}})
    (directory / "ray_trials.json").write_text(json.dumps(rows, indent=1, default=str))
    complete = [row for row in rows if row["complete"]]
    result = {"trials": len(rows), "complete": len(complete), "pruned": len(rows) - len(complete),
              "frames": sum(int(row["frames"] or 0) for row in complete)}
    if complete:
        best = (max if mode == "max" else min)(complete, key=lambda row: row["objective"])
        result.update(best_trial=best["trial"], best_value=best["objective"], best_params=best["params"])
        write_best_config(directory, cfg, best["params"], best["objective"], best["trial"])
    (directory / "result.json").write_text(json.dumps(result, indent=1, default=str))
    ray.shutdown()
    return result

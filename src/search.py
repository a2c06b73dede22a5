"""Search hyperparameters: `python src/search.py experiment=mountaincar_dqn_optuna` (see
docs/guide/scaling.md "Searches: `src/search.py`").

The study lives in `<search.dir>/study.journal` (default `outputs/searches/<search.study_name>`):
`search.resume=true` continues a killed search (finished trials are kept, interrupted ones run
again), `search.n_jobs=N` runs N trial processes sharing it, `search.backend=ray` runs the trials on
Ray Tune. Each trial is a normal run directory under `<search.dir>/trials/`.
"""

from __future__ import annotations

import sys

import hydra
from omegaconf import DictConfig

from rlpipe import quiet_third_party
from rlpipe.config import check_config
from rlpipe.errors import ConfigError, TrainingInterrupted
from rlpipe.search import check_search, prepare, run_optuna, write_results

quiet_third_party()


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
def main(cfg: DictConfig) -> None:
    try:
        check_search(cfg)
        check_config(cfg)
        directory = prepare(cfg)
        if cfg.search.get("backend", "optuna") == "ray":
            from rlpipe.search_ray import run_ray

            result = run_ray(cfg, directory)
        else:
            result = write_results(run_optuna(cfg, directory), cfg, directory)
    except ConfigError as err:
        print(f"config error: {err}", file=sys.stderr)
        sys.exit(2)
    except TrainingInterrupted as err:  # SIGINT, SIGTERM: the trials in flight were checkpointed and stopped
        print(f"search interrupted: its finished trials are kept in {directory}; continue it with "
              "search.resume=true", file=sys.stderr)
        sys.exit(128 + err.signum)
    print(f"{result['trials']} trials ({result['complete']} complete, {result['pruned']} pruned, "
          f"{result['frames']:,} frames) in {directory}")
    if "best_value" in result:
        print(f"best: trial {result['best_trial']}, objective {result['best_value']:.2f}, {result['best_params']}; "
              f"config: {directory / 'best_config.yaml'}")


if __name__ == "__main__":
    main()

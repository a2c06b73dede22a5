"""Train an agent: `python src/train.py algo=dqn env=mountaincar` (see README and conf/)."""

from __future__ import annotations

import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from rlpipe.agent import ConfigError, TrainingDiverged
from rlpipe.trainer import train


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
def main(cfg: DictConfig) -> float:
    try:
        summary = train(cfg, Path(HydraConfig.get().runtime.output_dir))
    except ConfigError as err:
        print(f"config error: {err}", file=sys.stderr)
        sys.exit(2)
    except TrainingDiverged as err:
        print(f"training diverged: {err}", file=sys.stderr)
        sys.exit(3)
    print(f"final greedy return over {summary['final_eval_episodes']} episodes: "
          f"{summary['final_return_mean']:.1f} +- {summary['final_return_std']:.1f} "
          f"({summary['iterations_per_s']:.0f} it/s); run dir: {HydraConfig.get().runtime.output_dir}")
    return summary["final_return_mean"]  # the objective Hydra sweepers optimise


if __name__ == "__main__":
    main()

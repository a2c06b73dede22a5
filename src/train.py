"""Train an agent: `python src/train.py algo=dqn env=mountaincar` (see docs/guide/running.md;
every key's default: rlpipe/schema.py).

`python src/train.py resume=<run dir>` continues that run, in its directory, from its latest checkpoint.
"""

from __future__ import annotations

import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from rlpipe import quiet_third_party
from rlpipe.config import saved_config
from rlpipe.errors import CollectorFailed, ConfigError, TrainingDiverged, TrainingInterrupted
from rlpipe.run_outputs import RUN_LOG, attach_run_log
from rlpipe.trainer import train

quiet_third_party()


def run_config(cfg: DictConfig) -> tuple[DictConfig, Path, bool]:
    """(config, run dir, resuming?): a resumed run keeps its own saved config and directory."""
    if cfg.get("resume") is None:
        return cfg, Path(HydraConfig.get().runtime.output_dir), False
    run_dir = Path(cfg.resume)
    if not (run_dir / "config.yaml").is_file():
        raise ConfigError(f"resume={run_dir} is not a run directory: it has no config.yaml")
    ignored = [o for o in HydraConfig.get().overrides.task if not o.startswith("resume=")]
    if ignored:
        print(f"resuming with the run's saved config; ignoring {' '.join(ignored)}", file=sys.stderr)
    return saved_config(run_dir / "config.yaml"), run_dir, True


def say(message: str, error: bool = False) -> None:
    """To the console and to the run directory's train.log."""
    print(message, file=sys.stderr if error else sys.stdout)
    (RUN_LOG.error if error else RUN_LOG.info)(message)


def rates(summary: dict, unit: str) -> str:
    """Frames/s, which means something for runs of a few long iterations too (PPO: 61 iterations in
    7.7 min printed "0 it/s"), then the iteration rate to three figures."""
    per_s = summary["seed_iterations_per_s"] if unit == "seed-iterations" else summary["iterations_per_s"]
    return f"{summary['frames_per_s']:,.0f} frames/s, {per_s:.3g} {unit}/s"


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
def main(cfg: DictConfig) -> float:
    attach_run_log()
    try:
        cfg, run_dir, resume = run_config(cfg)
        summary = train(cfg, run_dir, resume=resume)
    except ConfigError as err:
        say(f"config error: {err}", error=True)
        sys.exit(2)
    except TrainingDiverged as err:
        say(f"training diverged: {err}", error=True)
        sys.exit(3)
    except CollectorFailed as err:
        say(f"collector failed: {err}", error=True)
        sys.exit(4)
    except TrainingInterrupted as err:  # SIGINT / SIGTERM: saved, resumable, not finished
        say(str(err), error=True)
        sys.exit(128 + err.signum)
    except OSError as err:  # e.g. a full disk while saving: the message names the last good checkpoint
        say(f"error: {err}", error=True)
        sys.exit(1)
    if "members" in summary:  # several seeds: each member's final return, then over members
        seeds = summary["seeds"]
        say(f"final greedy return over {summary['final_eval_episodes']} episodes of each of {len(seeds)} members "
            f"(seeds {seeds[0]}..{seeds[-1]}): " + ", ".join(f"{v:.1f}" for v in summary["members"].values()))
        say(f"{len(seeds)} members (seeds {seeds[0]}..{seeds[-1]}): mean {summary['final_return_mean']:.1f}, "
            f"min {summary['final_return_min']:.1f}, max {summary['final_return_max']:.1f} "
            f"({rates(summary, 'seed-iterations')}); run dir: {run_dir}")
    else:
        say(f"final greedy return over {summary['final_eval_episodes']} episodes: "
            f"{summary['final_return_mean']:.1f} +- {summary['final_return_std']:.1f} "
            f"({rates(summary, 'iterations')}); run dir: {run_dir}")
    return summary["final_return_mean"]  # the objective Hydra sweepers optimise (several seeds: their mean)


if __name__ == "__main__":
    main()

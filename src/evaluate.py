"""Evaluate a trained agent: `python src/evaluate.py run=outputs/<run>` or `pretrained=<name>`.

Rebuilds env and policy from the run's saved config, loads a checkpoint, runs `episodes`
deterministic episodes on the unshaped env, prints mean, std, 5th percentile, min, max and success rate, and
writes them (with every episode's seed and return) to eval_<policy>_<checkpoint>.json.
`video=true` films the agent and the random policy. Options: conf/evaluate.yaml.
"""

from __future__ import annotations

import sys

import hydra
from omegaconf import DictConfig

from rlpipe import quiet_third_party
from rlpipe.errors import AgentLoadError
from rlpipe.evaluate_run import evaluate

quiet_third_party()


@hydra.main(version_base="1.3", config_path="../conf", config_name="evaluate")
def main(cfg: DictConfig) -> None:
    try:
        r = evaluate(cfg)
    except AgentLoadError as err:
        print(f"evaluate: {err}", file=sys.stderr)
        sys.exit(2)
    rate = (f"success rate {r['success_rate']:.0%} (success: {r['success']})" if r["success"] is not None
            else "no success criterion in the run's env config")
    print(f"{r['policy']} policy, {r['algo']} on {r['env']}, {r['episodes']} episodes (seeds {r['seed']}.."
          f"{r['seed'] + r['episodes'] - 1}): mean {r['mean']:.1f} +- {r['std']:.1f}, 5th percentile {r['p5']:.1f}, "
          f"min {r['min']:.1f}, "
          f"max {r['max']:.1f}, {rate}")
    for name, video in r.get("videos", {}).items():
        print(f"video ({name}): {video['path']} ({video['frames']} frames, returns "
              f"{', '.join(f'{x:.1f}' for x in video['returns'])})")
    print(f"report: {r['path']}")


if __name__ == "__main__":
    main()

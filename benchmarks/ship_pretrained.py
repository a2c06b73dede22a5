"""Ship a benchmark run's agent as a pretrained agent (`python src/evaluate.py pretrained=NAME`).

Copies the run's reported policy (validated_policy.pt where the run has one, else the
best-evaluated best_policy.pt) and its resolved config into src/rlpipe/pretrained/NAME/,
with the run's summary beside them, evaluates the shipped agent on 100 episodes (eval.json), and
writes a small preview GIF of one episode to docs/media/NAME.gif (shown by the README and
docs/index.md).

    python benchmarks/ship_pretrained.py dqn_mountaincar outputs/benchmarks/dqn_mountaincar/defaults/seed_0
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
from evaluate import evaluate  # noqa: E402
from rlpipe.observation_stats import policy_transforms  # noqa: E402
from rlpipe.saved_agents import PRETRAINED_DIR, load_agent  # noqa: E402
from rlpipe.video import record_episodes  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("name")
    parser.add_argument("run", type=Path)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=None,
                        help="episode i seeded seed + i (default: the run's seed + 2, its own test episodes); "
                             "e.g. 1000: seeds no training, evaluation or validation episode of the run used")
    args = parser.parse_args()
    dest = PRETRAINED_DIR / args.name
    dest.mkdir(parents=True, exist_ok=True)
    validated = args.run / "validated_policy.pt"
    shutil.copyfile(validated if validated.is_file() else args.run / "best_policy.pt", dest / "policy.pt")
    shutil.copyfile(args.run / "summary.json", dest / "training_summary.json")
    cfg = OmegaConf.load(args.run / "config.yaml")
    if "success" not in cfg.env:  # runs from before env.success existed: the env group's value
        groups = [OmegaConf.load(p) for p in sorted((ROOT / "conf" / "env").glob("*.yaml"))]
        cfg.env.success = next(g.success for g in groups if g.name == cfg.env.name
                               and g.get("kwargs") == cfg.env.get("kwargs"))
    (dest / "config.yaml").write_text(OmegaConf.to_yaml(cfg))
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        seed = [] if args.seed is None else [f"seed={args.seed}"]
        report = evaluate(compose("evaluate", overrides=[f"pretrained={args.name}", f"episodes={args.episodes}",
                                                         f"out={dest}", *seed]))
    Path(report["path"]).rename(dest / "eval.json")
    saved = load_agent(pretrained=args.name)  # the shipped files, as users load them (evaluate did too)
    preview = record_episodes(saved.cfg.env, saved.agent.policy, ROOT / "docs" / "media" / args.name, episodes=1,
                              seed=saved.cfg.seed + 2, policy_transforms=policy_transforms(saved.agent), fps=20,
                              frame_step=3, downscale=3, gif=True)
    print(json.dumps({"name": args.name, "mean": report["mean"], "std": report["std"],
                      "success_rate": report["success_rate"], "preview": preview}, indent=1))


if __name__ == "__main__":
    main()

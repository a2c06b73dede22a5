"""A refactor that moves code changes no number: three short runs (DQN MountainCar, PPO CartPole
on the compiled rollout, SAC Pendulum), trained by two source trees one after the other on this
machine, give the same metrics.csv rows but for the time columns.

    git worktree add /tmp/before <commit before the move>
    python benchmarks/move_identity.py /tmp/before . --out benchmarks/results/move_identity/<name>.json

Each tree trains with its own src/train.py and conf/ (its script's directory comes first on sys.path).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

TIME_COLUMNS = {"wall_time_s", "iterations_per_s"}
SHORT = ["trainer.progress_bar=false", "trainer.final_eval_episodes=5", "trainer.validation_episodes=5",
         "trainer.validation_candidates=2"]
RUNS = {
    "dqn_mountaincar": ["algo=dqn", "env=mountaincar", "num_seeds=2", "trainer.iterations=3000",
                        "trainer.eval_every=1000", "trainer.log_every=500"],
    "ppo_cartpole_rollout": ["experiment=cartpole_ppo_purejaxrl", "num_seeds=2", "trainer.iterations=30",
                             "trainer.eval_every=10", "trainer.log_every=10"],
    "sac_pendulum": ["algo=sac", "env=pendulum", "trainer.iterations=1500", "trainer.eval_every=500",
                     "trainer.log_every=250"],
}


def rows(run_dir: Path) -> dict[str, list[dict]]:
    members = sorted(run_dir.glob("seed_*")) or [run_dir]
    out = {}
    for m in members:
        with open(m / "metrics.csv") as f:
            out[m.name] = [{k: v for k, v in r.items() if k not in TIME_COLUMNS} for r in csv.DictReader(f)]
    return out


def train(tree: Path, overrides: list[str], run_dir: Path) -> None:
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    subprocess.run([sys.executable, str(tree / "src" / "train.py"), *overrides, *SHORT, f"hydra.run.dir={run_dir}"],
                   cwd=tree, env=env, check=True, capture_output=True, text=True)


def row(name: str, commits: dict, results: dict) -> dict:
    """A benchmarks/results/move_identity/ row (benchmarks/tables.py renders the table)."""
    return {
        "table": "move_identity", "row": name,
        "values": {"before / after": f"{commits['before']} / {commits['after']}",
                   **{run: "identical" if r["identical"] else "**different**" for run, r in results.items()}},
        "data": results, "command": " ".join(sys.argv), "commit": commits["after"],
        "commit_source": "the after side's HEAD (its working tree, where uncommitted)",
        "machine": "2-core AMD EPYC CPU box (AVX2, no AVX-512, no GPU), torch 2.13.0+cpu, torchrl 0.14.1",
        "date": subprocess.run(["date", "+%F"], capture_output=True, text=True).stdout.strip(),
        "tuned_on_these_seeds": False,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before", type=Path)
    parser.add_argument("after", type=Path)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, overrides in RUNS.items():
            sides = {}
            for side, tree in (("before", args.before), ("after", args.after)):
                run_dir = Path(tmp) / side / name
                train(tree.resolve(), overrides, run_dir)
                sides[side] = rows(run_dir)
            same = sides["before"] == sides["after"]
            results[name] = {"overrides": overrides + SHORT, "identical": same,
                             "rows": {m: len(r) for m, r in sides["after"].items()}}
            print(f"{name}: {'identical' if same else 'DIFFERENT'} ({results[name]['rows']})", flush=True)
    commits = {side: subprocess.run(["git", "-C", str(tree), "rev-parse", "--short", "HEAD"], capture_output=True,
                                    text=True).stdout.strip() for side, tree in (("before", args.before),
                                                                                  ("after", args.after))}
    args.out.write_text(json.dumps(row(args.out.stem, commits, results), indent=2) + "\n")
    sys.exit(0 if all(r["identical"] for r in results.values()) else 1)


if __name__ == "__main__":
    main()

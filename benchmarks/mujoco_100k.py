"""One row of the MuJoCo table at 100k env steps per member: ours (`num_seeds=3` in one process) and
SB3 2.9.2 with the same RL Zoo recipe, evaluated alike: every 5k steps 10 greedy episodes while
training, and at the end 100 episodes on episode seeds 10,000-10,099 of the last weights (ours and
SB3's), with our validated weights beside. Writes benchmarks/results/mujoco_100k/<algo>_<env>.json
and the row's figure (the members' band and SB3's curves against env steps).

    taskset -c 0 python src/train.py algo=sac env=halfcheetah num_seeds=3 seed=100 trainer.iterations=90000 \\
        hydra.run.dir=<ours>
    taskset -c 1 python benchmarks/sb3_mujoco.py sac HalfCheetah-v5 --steps 100000 --seed 100 --eval-every 5000 \\
        --out <sb3_100>        # then --seed 101, where one seed takes under 70 min
    python benchmarks/mujoco_100k.py sac halfcheetah --ours <ours> --sb3 <sb3_100> <sb3_101> --cpu-s <ours' CPU s>
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
import rlpipe  # noqa: E402
from rlpipe.run_outputs import read_metrics  # noqa: E402
from rlpipe.statistics import interval  # noqa: E402

FINAL_SEED, FINAL_EPISODES = 10_000, 100
# MR.Q at 100k env steps, Gymnasium v4, 10 seeds (facebookresearch/MRQ results/gym_results.txt): an
# anchor from another algorithm and env version, never a target.
MRQ_100K = {"halfcheetah": (7872, 1155), "hopper": (2249, 864), "walker2d": (3127, 1103), "ant": (2801, 1186),
            "humanoid": (522, 90)}
GYM_IDS = {"halfcheetah": "HalfCheetah-v5", "hopper": "Hopper-v5", "walker2d": "Walker2d-v5", "ant": "Ant-v5",
           "humanoid": "Humanoid-v5"}


def final_returns(member: Path, checkpoint: str) -> list[float]:
    with tempfile.TemporaryDirectory() as out:
        report = rlpipe.evaluate(run=member, checkpoint=checkpoint, episodes=FINAL_EPISODES, seed=FINAL_SEED, out=out)
    return report["returns"]


def tail(returns: list[float]) -> dict:
    x = np.asarray(returns)
    return {"mean": float(x.mean()), "std": float(x.std()), "p5": float(np.percentile(x, 5)), "min": float(x.min())}


def figure(algo: str, env: str, members: dict[int, Path], sb3: list[Path], path: Path) -> None:
    fig, ax = plt.subplots(figsize=(7, 4))
    curves = [read_metrics(m / "metrics.csv") for m in members.values()]
    evaluated = [[r for r in rows if r.get("eval_return_mean") is not None] for rows in curves]
    frames = np.array([r["frames"] for r in evaluated[0]], dtype=float)
    n = min(len(e) for e in evaluated)
    ys = np.array([[r["eval_return_mean"] for r in e[:n]] for e in evaluated])
    ax.fill_between(frames[:n], ys.min(0), ys.max(0), alpha=0.25, label=f"rlpipe, {len(members)} members (min-max)")
    ax.plot(frames[:n], ys.mean(0), label="rlpipe, members' mean")
    for d in sb3:
        points = [json.loads(line) for line in (d / "curve.jsonl").read_text().splitlines()]
        seed = json.loads((d / "run.json").read_text())["seed"]
        ax.plot([p["steps"] for p in points], [p["mean"] for p in points], "--", label=f"SB3 2.9.2, seed {seed}")
    ax.set_xlabel("Env steps per member")
    ax.set_ylabel("Greedy return (10 episodes)")
    ax.set_title(f"{algo.upper()} {GYM_IDS[env]}, 100k env steps")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("algo", choices=["sac", "td3"])
    parser.add_argument("env", choices=sorted(GYM_IDS))
    parser.add_argument("--ours", type=Path, required=True, help="our run directory (num_seeds > 1)")
    parser.add_argument("--sb3", type=Path, nargs="+", required=True, help="sb3_mujoco.py output directories")
    parser.add_argument("--cpu-s", type=float, required=True, help="our training process's CPU seconds")
    parser.add_argument("--notes", default="")
    args = parser.parse_args()
    config = json.loads((args.ours / "run_summary.json").read_text()) if (args.ours / "run_summary.json").is_file() \
        else {}
    members = {int(p.name.split("_")[1]): p for p in sorted(args.ours.glob("seed_*"))}
    summaries = {s: json.loads((m / "summary.json").read_text()) for s, m in members.items()}
    last = {s: tail(final_returns(m, "latest")) for s, m in members.items()}
    validated = {s: tail(final_returns(m, "validated")) for s, m in members.items()}
    means = np.array([last[s]["mean"] for s in members])
    low, high = interval([means], lambda x, axis=-1: x.mean(axis=axis))
    sb3 = []
    for d in args.sb3:
        final = json.loads((d / "final.json").read_text())
        sb3.append({"seed": json.loads((d / "run.json").read_text())["seed"], **{k: final[k] for k in
                    ("mean", "std", "p5", "min", "train_wall_s", "train_cpu_s")}})
    sb3_mean = float(np.mean([s["mean"] for s in sb3]))
    wall = max(s["wall_time_s"] for s in summaries.values())
    frames = summaries[next(iter(members))]["frames"] if "frames" in summaries[next(iter(members))] else None
    fig = ROOT / "docs" / "media" / f"mujoco_100k_{args.algo}_{args.env}.png"
    figure(args.algo, args.env, members, args.sb3, fig)
    commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    cpu_per_member = args.cpu_s / len(members)
    sb3_cpu = float(np.mean([s["train_cpu_s"] for s in sb3]))
    mrq = MRQ_100K[args.env]
    row = {
        "table": "mujoco_100k", "row": f"{args.algo}_{args.env}", "order": list(GYM_IDS).index(args.env),
        "values": {
            "algo / env": f"{args.algo.upper()} {GYM_IDS[args.env]}",
            "rlpipe, last weights (members' mean, 95% CI)":
                f"**{means.mean():.1f}** [{float(low):.1f}, {float(high):.1f}]",
            "members (last; validated)": ", ".join(f"{last[s]['mean']:.1f}" for s in members) + "; "
            + ", ".join(f"{validated[s]['mean']:.1f}" for s in members),
            "SB3 2.9.2 (per seed)": ", ".join(f"{s['mean']:.1f}" for s in sb3),
            "ours / SB3": f"{means.mean() / sb3_mean:.2f}",
            "CPU s per member: ours / SB3": f"{cpu_per_member:,.0f} / {sb3_cpu:,.0f}",
            "anchor: MR.Q 100k, v4": f"{mrq[0]} +- {mrq[1]}",
        },
        "data": {
            "frames_per_member": frames, "seeds": list(members),
            "members": {str(s): last[s] for s in members}, "validated": {str(s): validated[s] for s in members},
            "mean": float(means.mean()), "ci": [float(low), float(high)], "sb3": sb3,
            "cpu_s_per_member": cpu_per_member, "wall_s": wall, "sb3_cpu_s": sb3_cpu,
            "sb3_wall_s": [s["train_wall_s"] for s in sb3],
            "final_episodes": {"episodes": FINAL_EPISODES, "first_seed": FINAL_SEED},
            "reference": {"name": "MR.Q", "env_version": "v4", "steps": 100_000, "mean": mrq[0], "std": mrq[1],
                          "source": "facebookresearch/MRQ results/gym_results.txt (10 seeds)"},
            "summaries": {str(s): {k: summaries[s].get(k) for k in ("final_return_mean", "validated_iteration",
                                                                     "wall_time_s")} for s in members},
        },
        "command": " ".join(sys.argv),
        "commit": commit, "commit_source": config.get("commit", "the run's working tree"),
        "machine": "2-core AMD EPYC CPU box (AVX2, no AVX-512, no GPU), torch 2.13.0+cpu, torchrl 0.14.1, "
                   "one thread per run; ours and SB3 each on its own core (taskset)",
        "date": subprocess.run(["date", "+%F"], capture_output=True, text=True).stdout.strip(),
        "tuned_on_these_seeds": False, "notes": args.notes,
    }
    out = ROOT / "benchmarks" / "results" / "mujoco_100k" / f"{args.algo}_{args.env}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(row, indent=2) + "\n")
    print(json.dumps(row["values"], indent=2))


if __name__ == "__main__":
    main()

"""The reliability benchmark: every fault a user who must never lose a run can hit, one line each.

    bash benchmarks/faults.sh            # under 10 minutes on 2 cores; prints one line per fault and a count

Each check runs the real entry point (`src/train.py`) in a subprocess on a small MountainCar DQN
run (the torch env backend, so resumes are exact) and prints PASS, FAIL or SKIP (a check that
needs to mount a filesystem skips where that is not allowed).
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SMALL = ["trainer.eval_every=100", "trainer.log_every=50", "trainer.eval_episodes=2", "trainer.final_eval_episodes=3",
         "trainer.compile=false", "trainer.progress_bar=false", "algo.init_random_frames=200", "algo.buffer_size=5000",
         "trainer.checkpoint_every=100"]
DROP = ("wall_time_s", "iterations_per_s")
results: list[tuple[str, str, str]] = []


def train(args, cwd, **kwargs):
    return subprocess.run([sys.executable, str(ROOT / "src" / "train.py"), *args], cwd=cwd, capture_output=True,
                          text=True, timeout=600, **kwargs)


def start(args, cwd):
    return subprocess.Popen([sys.executable, str(ROOT / "src" / "train.py"), *args], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def rows(run: Path) -> list[dict]:
    import csv

    with open(run / "metrics.csv", newline="") as f:
        return [{k: v for k, v in r.items() if k not in DROP} for r in csv.DictReader(f)]


def report(name: str, ok: bool | None, detail: str = "") -> None:
    status = "SKIP" if ok is None else "PASS" if ok else "FAIL"
    results.append((name, status, detail))
    print(f"{status}  {name}{': ' + detail if detail else ''}", flush=True)


def mount_tmpfs(path: Path, options: str) -> bool:
    path.mkdir(parents=True, exist_ok=True)
    mount = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)], capture_output=True)
    return mount.returncode == 0


def wait_for_checkpoint(run: Path, proc, timeout=120) -> bool:
    deadline = time.time() + timeout
    while not list((run / "checkpoints").glob("iter_*.pt")):
        if proc.poll() is not None or time.time() > deadline:
            return False
        time.sleep(0.1)
    return True


def kill9(tmp: Path, tries: int) -> None:
    args = [*SMALL, "trainer.iterations=1500"]
    reference = train([*args, f"hydra.run.dir={tmp}/reference"], tmp)
    if reference.returncode != 0:
        return report("kill -9 at random points", False, "the uninterrupted run failed")
    expected = rows(tmp / "reference")
    summary = json.loads((tmp / "reference" / "summary.json").read_text())
    bad = []
    for i in range(tries):
        run = tmp / f"killed_{i}"
        proc = start([*args, f"hydra.run.dir={run}"], tmp)
        wait_for_checkpoint(run, proc)
        time.sleep(random.uniform(0, 3))  # mid-step, mid-save, mid-log, mid-evaluation
        proc.kill()
        proc.communicate()
        resumed = train([f"resume={run}"], tmp)
        same = resumed.returncode == 0 and rows(run) == expected
        if same:
            mine = json.loads((run / "summary.json").read_text())
            same = all(mine[k] == summary[k] for k in ("last_policy_return", "best_eval_policy_return", "frames"))
        if not same:
            bad.append(i)
    report(f"kill -9 at random points, then resume= ({tries} tries)", not bad,
           f"{tries - len(bad)} of {tries} resumed runs equal the uninterrupted one row for row")


def sigterm(tmp: Path) -> None:
    run = tmp / "sigterm"
    proc = start([*SMALL, "trainer.iterations=4000", f"hydra.run.dir={run}"], tmp)
    wait_for_checkpoint(run, proc)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    ok = proc.returncode == 143 and f"resume={run}" in err and not (run / "summary.json").exists()
    resumed = train([f"resume={run}"], tmp)
    ok = ok and resumed.returncode == 0 and (run / "summary.json").exists()
    report("SIGTERM: checkpoint, exit 143 (resumable), resume= finishes", ok, f"exit {proc.returncode}")


def read_only(tmp: Path) -> None:
    where = tmp / "readonly"
    if os.geteuid() == 0:  # root writes through file modes: a read-only filesystem instead
        if not mount_tmpfs(where, "ro,size=1m"):
            return report("read-only output directory", None, "cannot mount a read-only tmpfs here")
    else:
        where.mkdir()
        where.chmod(0o555)
    try:
        proc = train([*SMALL, f"hydra.run.dir={where}/run"], tmp)
        lines = proc.stderr.strip().splitlines()
        ok = proc.returncode == 1 and len(lines) == 1 and lines[0].startswith("error: cannot write the run directory")
        report("read-only output directory: one line, exit 1", ok, lines[-1] if lines else "")
    finally:
        if os.geteuid() == 0:
            subprocess.run(["umount", str(where)], check=False)


def full_disk(tmp: Path) -> None:
    disk = tmp / "disk"
    if not mount_tmpfs(disk, "size=3m"):
        return report("full disk during a checkpoint", None, "cannot mount a 3 MB tmpfs here")
    try:
        run = disk / "run"
        proc = train([*SMALL, "algo.buffer_size=20000", "trainer.iterations=2000", "trainer.keep_checkpoints=10",
                      f"hydra.run.dir={run}"], tmp)
        last = proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else ""
        ok = proc.returncode == 1 and "Traceback" not in proc.stderr and "the last good one is" in last
        if ok:  # the checkpoint it names is whole: resume= can continue from it
            import torch

            good = torch.load(last.rsplit("the last good one is ", 1)[1], weights_only=True)
            ok = good["iteration"] > 0 and not list(run.glob("**/*.tmp"))
        report("full disk (3 MB tmpfs) during a checkpoint: one line, last good checkpoint whole", ok, last[:140])
    finally:
        subprocess.run(["umount", str(disk)], check=False)


def concurrent(tmp: Path) -> None:
    where = tmp / "together"
    where.mkdir()
    procs = [start([*SMALL, "trainer.iterations=50", f"seed={s}"], where) for s in range(4)]
    codes = [p.wait(timeout=300) for p in procs]
    runs = sorted(p.parent for p in (where / "outputs").glob("*/*/summary.json"))
    seeds = sorted(json.loads((r / "summary.json").read_text())["seed"] for r in runs)
    report("4 runs started at once: 4 directories, each its own", codes == [0] * 4 and seeds == [0, 1, 2, 3],
           f"{len(runs)} run directories, seeds {seeds}")


def corrupt_latest(tmp: Path) -> None:
    run = tmp / "corrupt"
    first = train([*SMALL, "trainer.iterations=300", f"hydra.run.dir={run}"], tmp)
    (run / "summary.json").unlink()
    latest = run / "checkpoints" / "iter_00000300.pt"
    latest.write_bytes(latest.read_bytes()[: latest.stat().st_size // 3])
    resumed = train([f"resume={run}"], tmp)
    notes = [line for line in resumed.stderr.splitlines() if line.startswith("resume: ")]
    ok = first.returncode == 0 and resumed.returncode == 0 and len(notes) == 1 and (run / "summary.json").exists()
    report("resume= onto a truncated latest checkpoint: one line, continues from the one before", ok,
           notes[0][:120] if notes else "")


BAD_OVERRIDES = [
    "trainer.iterations=1.5", "trainer.iterations=-3", "algo.gama=0.9", "+algo.unknown=1", "algo.lr=-1", "algo.lr=nan",
    "env.reward_shaping.position_coef=inf", "algo.gamma=1.5", "env=mountaincat", "algo=ppo", "env.num_envs=0",
    "num_seeds=0", "collector.num_workers=0", "collector.num_workers=1000000", "device=cuda", "device=tpu",
    "env.backend=jax", "algo.batch_size=0", "algo.exploration.eps_end=2", "trainer.final_policy=best",
    "algo.target_update.period=0", "env.name=MountainCarContinuous-v0", "resume=/nonexistent",
    "algo=a2c env=cartpole algo.actor.network=transformer", "algo=a2c env=cartpole algo.gae_lambda=2",
    "algo=a2c env=cartpole num_seeds=2 algo.actor.network=lstm", "+trainer.iters=5", "seed=abc",
]


def bad_overrides(tmp: Path) -> None:
    clean = 0
    failed = []
    for override in BAD_OVERRIDES:
        proc = train([*SMALL, *override.split(), f"hydra.run.dir={tmp}/bad/{clean + len(failed)}"], tmp)
        if proc.returncode != 0 and "Traceback" not in proc.stderr and proc.stderr.strip():
            clean += 1
        else:
            failed.append(override)
    report(f"bad overrides refused without a traceback ({len(BAD_OVERRIDES)})", not failed,
           f"{clean} of {len(BAD_OVERRIDES)}" + (f"; not: {', '.join(failed)}" if failed else ""))


def main() -> None:
    random.seed(int(os.environ.get("FAULTS_SEED", "0")))
    tries = int(os.environ.get("KILL_TRIES", "10"))
    start_time = time.time()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for check in (lambda: kill9(tmp, tries), lambda: sigterm(tmp), lambda: read_only(tmp),
                      lambda: full_disk(tmp), lambda: concurrent(tmp), lambda: corrupt_latest(tmp),
                      lambda: bad_overrides(tmp)):
            check()
    passed = sum(status == "PASS" for _, status, _ in results)
    skipped = sum(status == "SKIP" for _, status, _ in results)
    print(f"{passed} of {len(results)} faults handled ({skipped} skipped) in {(time.time() - start_time) / 60:.1f} min")
    sys.exit(0 if passed + skipped == len(results) else 1)


if __name__ == "__main__":
    main()

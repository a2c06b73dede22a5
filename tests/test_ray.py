"""Ray workers (collector=ray) and what a failing collector does to a run."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from functools import partial
from pathlib import Path

import pytest
import torch
from hydra.utils import instantiate

from conftest import ROOT, SMALL, compose_config, run_train
from rlpipe.config import check_config
from rlpipe.envs import make_env
from rlpipe.errors import CollectorFailed, ConfigError

# One test process at a time starts a local Ray (pyproject: --dist loadgroup): two Ray clusters on 2
# cores, beside the other tests, slowed a Ray test from ~50 s to over 6 min.
pytestmark = pytest.mark.xdist_group("ray")

RAY = ["collector=ray", "collector.num_workers=2", "collector.num_cpus=2"]
FEW = ["trainer.eval_every=10", "trainer.log_every=10", "trainer.checkpoint_every=10", "trainer.eval_episodes=2",
       "trainer.final_eval_episodes=2", "trainer.compile=false", "trainer.progress_bar=false"]
# What a worker's env and policy repr holds (Ray prints each actor's repr for its log prefix) and Ray's own prefixes.
NOISE = ("TransformedEnv(", "TensorDictModule(", "ProbabilisticActor(", "QValueActor(", "pid=", "(raylet)")


def _console(result) -> list[str]:
    """The run's non-blank console lines, stdout's then stderr's."""
    return [line for line in (result.stdout + result.stderr).splitlines() if line.strip()]


def _first_batch(cfg, agent):
    factories = [partial(make_env, cfg.env, train=True, seed=2 * w) for w in range(2)]  # as the trainer seeds them
    collector = instantiate(cfg.collector, _convert_="all", create_env_fn=factories, policy=agent.collect_policy,
                            frames_per_batch=2 * 2 * 16, total_frames=64)
    batch = next(iter(collector)).clone()
    collector.shutdown()
    return batch


def test_ray_batches_have_the_structure_of_the_local_collectors():
    pytest.importorskip("ray")
    from rlpipe.algos.a2c import make_agent

    cfgs = {name: compose_config(["algo=a2c", "env=lunarlander_continuous", "env.num_envs=2", *extra])
            for name, extra in (("ray", RAY), ("local", ["collector.num_workers=2"]))}
    agent = make_agent(cfgs["local"].algo, make_env(cfgs["local"].env, train=True, seed=0), iterations=10)
    ray_batch, local_batch = _first_batch(cfgs["ray"], agent), _first_batch(cfgs["local"], agent)
    assert ray_batch.shape == local_batch.shape == (2, 2, 16)  # [worker, env copy, time]
    keys = [set(k for k in b.keys(True, True) if (k[0] if isinstance(k, tuple) else k) != "collector")
            for b in (ray_batch, local_batch)]  # bookkeeping (trajectory ids) aside
    assert keys[0] == keys[1]
    first = ray_batch["observation"][:, :, 0].reshape(4, -1)
    assert len({tuple(o.tolist()) for o in first}) == 4  # every worker and copy seeded apart
    torch.testing.assert_close(ray_batch["observation"][:, :, 0], local_batch["observation"][:, :, 0])


@pytest.mark.parametrize("algo, workers", [("a2c", 2), ("dqn", 3), ("td3", 2)])  # 3 workers share the 2 CPUs
def test_ray_workers_train_a_few_iterations(tmp_path, algo, workers):
    pytest.importorskip("ray")
    args = {"a2c": ["algo=a2c", "env=cartpole", "env.num_envs=2", "algo.num_steps=8"], "dqn": [*SMALL],
            "td3": [*[o for o in SMALL if not o.startswith("algo.")], "algo=td3", "env=pendulum",
                    "algo.init_random_frames=40", "algo.batch_size=16", "algo.actor.num_cells=[16]",
                    "algo.critic.num_cells=[16]"]}[algo]
    result = run_train([*args, *RAY, f"collector.num_workers={workers}", "trainer.iterations=20", *FEW,
                        f"hydra.run.dir={tmp_path}/run"], cwd=tmp_path, timeout=600)
    assert result.returncode == 0, result.stderr[-3000:]
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    per_iteration = workers * 2 * 8 if algo == "a2c" else workers * 4  # workers x copies x steps; DQN: x 4 frames
    assert summary["iterations"] == 20 and summary["frames"] >= 20 * per_iteration
    # The console: Ray's start-up line (stderr) and the result (stdout); a fresh machine's first Ray run adds one
    # (Ray saved a new authentication token). Before collectors.RAY_QUIET_INIT Ray forwarded every worker's repr,
    # its env and policy: 69 lines on stdout and 70 on stderr for 2 CartPole workers.
    console = _console(result)
    assert not [line for line in console if any(n in line for n in NOISE)], "\n".join(console[:40])
    assert sum(line.startswith(f"ray: {workers} env workers started on ") for line in console) == 1, console
    assert len(console) <= 3 and result.stdout.strip().startswith("final greedy return"), "\n".join(console[:40])


def _ray_collector_pids(pid: int) -> list[int]:
    """The processes under `pid` that are Ray collector actors (a local Ray's raylet is the driver's child,
    the actors the raylet's), from /proc: Ray titles an actor's process "ray::<class>.<method>"."""
    children: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:  # /proc/<pid>/stat: "pid (comm) state ppid ..."
            parent = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            continue
        children.setdefault(parent, []).append(int(entry.name))
    found, todo = [], [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            todo.append(child)
            try:
                if (Path("/proc") / str(child) / "cmdline").read_bytes().startswith(b"ray::Collector"):
                    found.append(child)
            except OSError:
                pass
    return found


def test_a_lost_ray_worker_ends_the_run_in_one_line(tmp_path):
    """A Ray worker killed mid-run (as a lost node takes its actors): exit 4 and, after Ray's start-up line,
    the one "collector failed:" line naming the last checkpoint; before RAY_QUIET_INIT and quiet_ray_driver
    that line came after the surviving worker's repr and Ray's 600-character "(raylet) A worker died" line."""
    pytest.importorskip("ray")
    if not Path("/proc/self/stat").is_file():
        pytest.skip("finds the Ray worker processes in /proc")
    run = tmp_path / "run"
    args = ["algo=a2c", "env=cartpole", "env.num_envs=2", "algo.num_steps=8", *RAY, "trainer.iterations=1000000",
            *FEW, f"hydra.run.dir={run}"]
    proc = subprocess.Popen([sys.executable, str(ROOT / "src" / "train.py"), *args], cwd=tmp_path, text=True,
                            env=dict(os.environ, PYTHONWARNINGS="ignore"), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 400  # Ray's start: ~35 s here beside other jobs on 2 cores
        while not list((run / "checkpoints").glob("iter_*.pt")):
            assert proc.poll() is None and time.monotonic() < deadline, "no checkpoint from the Ray run"
            time.sleep(0.2)
        workers = _ray_collector_pids(proc.pid)
        assert len(workers) == 2, workers
        os.kill(workers[0], signal.SIGKILL)
        stdout, stderr = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    console = _console(subprocess.CompletedProcess(args, proc.returncode, stdout, stderr))
    assert proc.returncode == 4, "\n".join(console[-40:])
    assert console[-1].startswith("collector failed: the collector failed after iteration ") and (
        "ActorDiedError" in console[-1] and "the last good checkpoint is " in console[-1]), console[-1]
    assert not [line for line in console if any(n in line for n in NOISE)], "\n".join(console[:40])
    assert len(console) <= 3, "\n".join(console)  # with the start-up line (and a fresh machine's token line)


def test_collector_ray_without_ray_installed_is_one_line(monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "ray" else real(name, *a))
    with pytest.raises(ConfigError, match=r'collector=ray needs Ray, an optional extra: pip install -e "\.\[ray\]"'):
        check_config(compose_config(RAY))


def test_a_collector_that_fails_stops_the_run_with_the_last_checkpoint(tmp_path):
    from rlpipe.trainer import train

    cfg = compose_config([*SMALL, "trainer.checkpoint_every=1", "collector._target_=conftest.FailingCollector",
                          "algo.init_random_frames=0"])
    with pytest.raises(CollectorFailed, match=r"the collector failed after iteration 2 \(RuntimeError: worker 1 "
                                              r"died unexpectedly\); the last good checkpoint is .*iter_00000002\.pt"):
        train(cfg, tmp_path / "run")
    from rlpipe.run_directory import load_checkpoint

    assert load_checkpoint(tmp_path / "run" / "checkpoints" / "iter_00000002.pt")["iteration"] == 2

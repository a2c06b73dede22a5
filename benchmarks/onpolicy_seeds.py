"""On-policy seeds against PureJaxRL, side by side on one core (issue 32): PPO CartPole-v1 at
PureJaxRL's published config (`experiment=cartpole_ppo_purejaxrl`) for K seeds, this project's
`num_seeds=K` against PureJaxRL's `jax.jit(jax.vmap(train))` (benchmarks/purejaxrl_ppo.py); and A2C
LunarLanderContinuous's frames/s at K seeds.

The timed region is the same work on both sides:
- the whole process, from the interpreter's start to the last update, compile included, with a
  cold cache (a fresh TORCHINDUCTOR_CACHE_DIR; JAX keeps no cache unless asked);
- one core (`taskset -c <core>`) and one thread: torch threads 1 and TORCHINDUCTOR_COMPILE_THREADS=1;
  XLA without its Eigen thread pool;
- no evaluation inside it beyond the project's setup evaluation of the untrained members (one
  episode each, batched; its time is printed as `setup_eval_s`), then the same greedy evaluation of
  every member afterwards: `--eval-episodes` fresh episodes each, argmax actions, solved at 500;
- pairs alternate which side runs first; the table gives the median of the pairs. With
  `--parallel`, the two sides of a pair run at the same time, one on each core (each the other's
  busy neighbour), and swap cores from pair to pair.

    pip install -e ".[dev]"   # and in a venv of its own (gymnax pins gymnasium<1.4):
    python3 -m venv jaxvenv && jaxvenv/bin/pip install -r benchmarks/requirements-purejaxrl.txt
    python benchmarks/onpolicy_seeds.py --seeds 1 16 64 --pairs 3 --jax-python /path/to/jax/venv/bin/python
    python benchmarks/onpolicy_seeds.py --seeds 64 --parallel --jax-python ...   # both sides at once, cores 0 and 1
    python benchmarks/onpolicy_seeds.py --a2c 1 8          # A2C LunarLanderContinuous frames/s
    python benchmarks/onpolicy_seeds.py --profile 16 --also collector=sync   # ms per iteration by section

Each measurement is one JSON line on stdout (and appended to `--out`).
"""

import time

START = time.perf_counter()  # before torch's import: the timed region is the whole process

import argparse  # noqa: E402
import json  # noqa: E402
import os  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PPO = ["experiment=cartpole_ppo_purejaxrl", "trainer.eval_every=1000000", "trainer.eval_episodes=1",
       "trainer.checkpoint_every=1000000", "trainer.log_every=61", "trainer.progress_bar=false",
       "trainer.torch_threads=1"]
A2C = ["experiment=lunarlander_a2c", "trainer.eval_every=1000000", "trainer.eval_episodes=1",
       "trainer.checkpoint_every=1000000", "trainer.log_every=50", "trainer.progress_bar=false",
       "trainer.torch_threads=1"]


def torch_side(k: int, seed: int, overrides: list[str], eval_episodes: int, iterations: int | None) -> dict:
    """This project's run of K members in this process: setup and the loop timed, then the greedy
    evaluation of every member outside it."""
    from hydra import compose, initialize_config_dir

    import rlpipe  # noqa: F401  (registers the schemas)
    from rlpipe.envs import make_env
    from rlpipe.evaluation import episode_returns
    from rlpipe.seeding import purpose_seeds
    from rlpipe.trainer import loop, setup

    extra = [f"trainer.iterations={iterations}"] if iterations else []
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("config", overrides=[*overrides, f"num_seeds={k}", f"seed={seed}", *extra])
    run_dir = Path(tempfile.mkdtemp(prefix="onpolicy_")) / "run"
    setup_start = time.perf_counter()
    run = setup(cfg, run_dir, False, None, None)
    setup_s = time.perf_counter() - setup_start
    loop(run)
    wall = time.perf_counter() - START
    env = make_env(cfg.env, train=False, seed=purpose_seeds(run.seeds, "test"), num_envs=eval_episodes)
    returns = episode_returns(env, run.agent.policy, cfg.env.max_episode_steps).reshape(k, -1)
    import torch

    return {"side": "rlpipe", "algo": cfg.algo.name, "env": cfg.env.name, "seeds": k, "wall_s": round(wall, 2),
            "setup_s": round(setup_s, 2), "frames_per_member": run.frames // k,
            "frames_per_s": round(run.frames / wall, 1),
            "greedy_returns": [round(x, 1) for x in returns.mean(1).tolist()],
            # CartPole's greedy maximum is 500 (the time limit): a member whose every episode reaches it
            "greedy_solved": int((returns.min(1).values >= 500).sum()) if cfg.env.name == "CartPole-v1" else None,
            "versions": {"torch": torch.__version__}}


def profile(k: int, seed: int, overrides: list[str], iterations: int, warmup: int) -> dict:
    """Where one iteration's time goes, past `warmup` iterations (compiles done): the collector's
    batch, the gradient steps (minibatch assembly, GAE and the compiled update: what the trainer
    does between batches) and the rest, in ms per iteration."""
    from hydra import compose, initialize_config_dir

    import rlpipe  # noqa: F401
    from rlpipe.trainer import loop, setup

    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("config", overrides=[*overrides, f"num_seeds={k}", f"seed={seed}",
                                           f"trainer.iterations={iterations}"])
    run = setup(cfg, Path(tempfile.mkdtemp(prefix="onpolicy_")) / "run", False, None, None)
    spent = {"collector": 0.0, "update": 0.0}
    count = {"batches": 0}
    inner = run.collector
    batches = iter(inner)

    class Timed:  # the collector, its batches timed once the warm-up is over
        def __iter__(self):
            while True:
                start = time.perf_counter()
                try:
                    batch = next(batches)
                except StopIteration:
                    return
                count["batches"] += 1
                if count["batches"] > warmup:
                    spent["collector"] += time.perf_counter() - start
                    if count["batches"] == warmup + 1:
                        spent["start"] = start
                yield batch

        def __getattr__(self, name):  # shutdown, the env snapshot
            return getattr(inner, name)

    update = run.update

    def timed_update(minibatch):
        start = time.perf_counter()
        out = update(minibatch)
        if count["batches"] > warmup:
            spent["update"] += time.perf_counter() - start
        return out

    run.collector, run.update = Timed(), timed_update
    loop(run)
    run.collector = inner
    n = iterations - warmup
    total = (time.perf_counter() - spent["start"]) / n * 1000
    collector, steps = spent["collector"] / n * 1000, spent["update"] / n * 1000
    return {"profile": cfg.collector._target_, "seeds": k, "iterations_timed": n, "ms_per_iteration": round(total, 1),
            "collector_ms": round(collector, 1), "update_calls_ms": round(steps, 1),
            "rest_ms (GAE, minibatches, bookkeeping)": round(total - collector - steps, 1)}


def child(command: list[str], core: int, env: dict) -> dict:
    return wait(start(command, core, env), command)


def start(command: list[str], core: int, env: dict) -> subprocess.Popen:
    return subprocess.Popen(["taskset", "-c", str(core), *command], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def wait(proc: subprocess.Popen, command: list[str]) -> dict:
    out, err = proc.communicate()
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed ({proc.returncode}):\n{err[-3000:]}")
    return json.loads(out.strip().splitlines()[-1])


def one_thread_env() -> dict:
    return dict(os.environ, TORCHINDUCTOR_COMPILE_THREADS="1", OMP_NUM_THREADS="1", PYTHONWARNINGS="ignore",
                TORCHINDUCTOR_CACHE_DIR=tempfile.mkdtemp(prefix="inductor_cold_"),
                XLA_FLAGS="--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="*", default=[], help="PPO CartPole: these K")
    parser.add_argument("--a2c", type=int, nargs="*", default=[], help="A2C LunarLanderContinuous: these K")
    parser.add_argument("--a2c-iterations", type=int, default=300)
    parser.add_argument("--pairs", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument("--core", type=int, default=1)
    parser.add_argument("--parallel", action="store_true", help="a pair's two sides at once, on cores 0 and 1")
    parser.add_argument("--jax-python", default=None, help="the interpreter with jax, optax and gymnax (none: skip)")
    parser.add_argument("--also", nargs="*", default=[], help="overrides added to this project's runs")
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--profile", type=int, metavar="K", help="PPO at K members: ms per iteration by section")
    parser.add_argument("--profile-iterations", type=int, default=40)
    parser.add_argument("--one", nargs=2, metavar=("ALGO", "K"), help=argparse.SUPPRESS)  # the child's mode
    args = parser.parse_args()

    if args.profile:
        if os.environ.get("RLPIPE_PROFILE_CHILD"):
            print(json.dumps(profile(args.profile, args.seed, PPO + args.also, args.profile_iterations, 10)))
            return
        command = [sys.executable, str(Path(__file__).resolve()), "--profile", str(args.profile),
                   "--profile-iterations", str(args.profile_iterations), "--seed", str(args.seed), "--also", *args.also]
        print(json.dumps(child(command, args.core, dict(one_thread_env(), RLPIPE_PROFILE_CHILD="1"))))
        return
    if args.one:
        algo, k = args.one[0], int(args.one[1])
        overrides = (PPO if algo == "ppo" else A2C) + args.also
        print(json.dumps(torch_side(k, args.seed, overrides, args.eval_episodes,
                                    args.a2c_iterations if algo == "a2c" else None)))
        return

    me = [sys.executable, str(Path(__file__).resolve())]
    common = ["--seed", str(args.seed), "--eval-episodes", str(args.eval_episodes), "--also", *args.also]

    def record(result: dict) -> None:
        line = json.dumps(result)
        print(line, flush=True)
        if args.out is not None:
            with open(args.out, "a") as f:
                f.write(line + "\n")

    for k in args.seeds:
        walls = {"rlpipe": [], "purejaxrl": []}
        commands = {"rlpipe": [*me, "--one", "ppo", str(k), *common]}
        if args.jax_python:
            commands["purejaxrl"] = [args.jax_python, str(ROOT / "benchmarks" / "purejaxrl_ppo.py"), "--seeds", str(k),
                                     "--seed", str(args.seed), "--eval-episodes", str(args.eval_episodes)]
        for pair in range(args.pairs):
            sides = list(commands) if pair % 2 == 0 else list(commands)[::-1]
            if args.parallel:  # the first side on core 0, the other on core 1, at once
                procs = {side: start(commands[side], core, one_thread_env()) for core, side in enumerate(sides)}
                results = {side: dict(wait(proc, commands[side]), core=sides.index(side))
                           for side, proc in procs.items()}
            else:
                results = {side: child(commands[side], args.core, one_thread_env()) for side in sides}
            for side in sides:
                result = dict(results[side], pair=pair)
                walls[side].append(result["wall_s"])
                record(result)
        medians = {side: statistics.median(w) for side, w in walls.items() if w}
        summary = {"summary": "ppo_cartpole", "seeds": k, "median_wall_s": medians, "pairs": args.pairs}
        if len(medians) == 2:
            summary["ratio_rlpipe_over_purejaxrl"] = round(medians["rlpipe"] / medians["purejaxrl"], 2)
        record(summary)
    for k in args.a2c:
        record(child([*me, "--one", "a2c", str(k), *common, "--a2c-iterations", str(args.a2c_iterations)],
                     args.core, one_thread_env()))


if __name__ == "__main__":
    main()

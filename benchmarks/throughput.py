"""Trainer updates/s next to a minimal plain PyTorch + Gymnasium loop of the same maths, measured in
one process, alternating, so that the machine's noise hits both alike.

    python benchmarks/throughput.py [--updates 6000] [--repeats 2]
    python benchmarks/throughput.py --seeds 1 4 8 16 32 [--sb3]     # several seeds in one process
    python benchmarks/throughput.py --sb3-pairs 4                   # SB3 and K=1, alternating

`--seeds`: the defaults with `num_seeds=K` in seed-iterations/s (K x iterations/s: the work of K
one-seed runs), next to the compute floor at the same K (K bare stacked DQN updates: a 2-100-50-3
MLP per member with `bmm`, batch 256 each, target forward, MSE, fused Adam; nothing else), the plain
loop with fused Adam (one seed), and with `--sb3` Stable-Baselines3's DQN on the same recipe (the
`bench` extra). Each trainer row runs in its own process, so its peak RSS is its own. The plain
loop, the floor (5 chunks, the median) and SB3 (beside K=1) are timed just before and just after
the row they divide, which uses their mean: this machine drifts by up to 1.5x within a run.
`--sb3-pairs N`: SB3, then the K=1 row, N times, then SB3 once more; each K=1 row is divided by the
mean of the SB3 runs either side of it.

Rows: the `algo=dqn env=mountaincar` defaults (4 env copies x 1 step + 1 update per iteration) and
`experiment=mountaincar_dqn_tutorial` (1 env x 4 steps + 1 update). Each loop runs that config's
structure: `env.num_envs` copies x (`algo.frames_per_batch` / copies) steps per batch, then
`algo.updates_per_batch` Adam steps on minibatches of 256, i.e. 4 frames per update (the
tutorial's "iteration"); its maths: the shaped reward, undiscounted, time-limit ends terminal, an
epsilon-greedy 2-100-50-3 Q-network at the end of the schedule (epsilon 0.01 under the 0.1 floor:
random 10.9% of the time, where 125k of the 150k updates run), a 100k FIFO replay, a hard target
update every 1000 steps. The plain loop is eager, as a reader would write it (Gymnasium envs in a
list, numpy replay), with torch's default Adam, and again with `fused=True` (what the trainer uses);
the trainer runs with its defaults (`trainer.compile=true`) and is timed from its own per-interval
rates once compiled. Rates are updates/s: tutorial iterations (4 frames + 1 update) per second.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from functools import partial
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from torch import nn

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))


def plain_loop(updates: int, num_envs: int, frames_per_batch: int, updates_per_batch: int, epsilon: float,
               fused: bool, seed: int = 0, warmup_frames: int = 10_000) -> float:
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    envs = [gym.make("MountainCar-v0") for _ in range(num_envs)]  # plain envs: cheaper per step than gym.vector
    obs = np.stack([env.reset(seed=seed + i)[0] for i, env in enumerate(envs)])

    def net():
        return nn.Sequential(nn.Linear(2, 100), nn.ReLU(), nn.Linear(100, 50), nn.ReLU(), nn.Linear(50, 3))

    q, target = net(), net()
    target.load_state_dict(q.state_dict())
    optimizer = torch.optim.Adam(q.parameters(), lr=5e-4, fused=fused)
    capacity, batch, gamma, steps_per_batch = 100_000, 256, 1.0, frames_per_batch // num_envs
    b_obs, b_next = np.zeros((capacity, 2), np.float32), np.zeros((capacity, 2), np.float32)
    b_act, b_rew, b_term = np.zeros(capacity, np.int64), np.zeros(capacity, np.float32), np.zeros(capacity, np.float32)
    size = pos = 0
    step = 0

    def collect(eps: float) -> None:
        nonlocal size, pos
        for _ in range(steps_per_batch):
            with torch.no_grad():
                action = q(torch.as_tensor(obs)).argmax(-1).numpy()
            explore = rng.random(num_envs) < eps
            action = np.where(explore, rng.integers(3, size=num_envs), action)
            idx = (pos + np.arange(num_envs)) % capacity
            for i, env in enumerate(envs):
                nxt, reward, terminated, truncated, _ = env.step(int(action[i]))
                reward += 0.1 * (nxt[0] + 1.2) + 0.1 * abs(nxt[1])  # the training env's shaping
                # time-limit ends terminal, as in the defaults
                b_obs[idx[i]], b_next[idx[i]], b_act[idx[i]], b_rew[idx[i]] = obs[i], nxt, action[i], reward
                b_term[idx[i]] = terminated or truncated
                obs[i] = env.reset()[0] if terminated or truncated else nxt
            pos = (pos + num_envs) % capacity
            size = min(size + num_envs, capacity)

    def learn() -> None:
        nonlocal step
        i = rng.integers(size, size=batch)
        o, a, r = torch.from_numpy(b_obs[i]), torch.from_numpy(b_act[i]), torch.from_numpy(b_rew[i])
        n, d = torch.from_numpy(b_next[i]), torch.from_numpy(b_term[i])
        with torch.no_grad():
            y = r + gamma * (1.0 - d) * target(n).max(1).values
        loss = ((q(o).gather(1, a[:, None]).squeeze(1) - y) ** 2).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        step += 1
        if step % 1000 == 0:
            target.load_state_dict(q.state_dict())

    for _ in range(-(-warmup_frames // frames_per_batch)):
        collect(1.0)
    start = time.perf_counter()
    for _ in range(updates // updates_per_batch):
        collect(epsilon)
        for _ in range(updates_per_batch):
            learn()
    return updates_per_batch * (updates // updates_per_batch) / (time.perf_counter() - start)


def final_epsilon(cfg) -> float:
    """The collector's probability of a random action at the schedule's end, any floor included."""
    x = cfg.algo.exploration
    return x.eps_end + (1 - x.eps_end) * x.base_epsilon


SETTINGS = ["trainer.log_every=25", "trainer.checkpoint_every=1000000", "trainer.progress_bar=false",
            "trainer.final_eval_episodes=1", "trainer.eval_episodes=1", "algo.exploration.eps_init=0.01",
            "algo.exploration.eps_end=0.01"]


def trainer_loop(cfg, updates: int) -> float:
    from rlpipe.run_outputs import read_metrics
    from rlpipe.trainer import train

    iterations = updates // cfg.algo.updates_per_batch
    cfg.trainer.iterations = cfg.trainer.eval_every = iterations
    with tempfile.TemporaryDirectory() as run:
        train(cfg, Path(run))
        first = Path(run) if cfg.num_seeds == 1 else Path(run) / f"seed_{cfg.seed}"  # every member logs the rate
        rows = read_metrics(first / "metrics.csv")
    # Per-interval rates once compiled (after a sixth of the run), without the final, evaluated row.
    rates = [r["iterations_per_s"] for r in rows[1:-1] if r["iteration"] > iterations // 6]
    return statistics.median(rates) * cfg.algo.updates_per_batch


def floor_update(members: int, iterations: int, batch: int = 256, device: str = "cpu", chunks: int = 1) -> float:
    """Seconds per iteration of K bare stacked DQN updates (the compute floor): the median over
    `chunks` timed chunks of `iterations` each, as the trainer's rate is a median of intervals."""
    torch.manual_seed(0)
    torch.set_default_device(device)
    sizes = [(2, 100), (100, 50), (50, 3)]
    online = [(torch.randn(members, o, i) * 0.1, torch.zeros(members, o)) for i, o in sizes]
    params = [t.requires_grad_() for layer in online for t in layer]
    target = [(w.detach().clone(), b.detach().clone()) for w, b in online]
    optimizer = torch.optim.Adam(params, lr=5e-4, fused=True)
    obs, nxt = torch.randn(members, batch, 2), torch.randn(members, batch, 2)
    act, rew = torch.randint(0, 3, (members, batch, 1)), torch.randn(members, batch)
    term = torch.rand(members, batch) < 0.05

    def q(x, layers):
        for j, (w, b) in enumerate(layers):
            x = torch.baddbmm(b.unsqueeze(1), x, w.transpose(1, 2))
            x = torch.relu(x) if j < len(layers) - 1 else x
        return x

    def step():
        with torch.no_grad():
            y = rew + (~term) * q(nxt, target).max(-1).values
        loss = ((q(obs, online).gather(-1, act).squeeze(-1) - y) ** 2).mean(-1).sum()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()

    for _ in range(50):
        step()
    sync = torch.cuda.synchronize if device.startswith("cuda") else (lambda: None)
    sync()
    seconds = []
    for _ in range(chunks):
        start = time.perf_counter()
        for _ in range(iterations):
            step()
        sync()
        seconds.append((time.perf_counter() - start) / iterations)
    torch.set_default_device("cpu")
    return statistics.median(seconds)


def sb3_rate(updates: int, seed: int = 0) -> float:
    """SB3 2.9.2's DQN on the defaults' recipe (4 envs x 1 step + 1 update of 256, 100k buffer,
    2-100-50-3, lr 5e-4, undiscounted, the same shaping, target every 1000 updates), timed after
    its random warm-up: updates per second."""
    from stable_baselines3 import DQN
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.env_util import make_vec_env

    class Shaped(gym.RewardWrapper):
        def reward(self, reward):
            position, velocity = self.unwrapped.state
            return reward + 0.1 * (position + 1.2) + 0.1 * abs(velocity)

    class Clock(BaseCallback):
        def _on_step(self):
            if self.num_timesteps == 10_000 + 4 * 200:  # past learning_starts and SB3's own warm-up
                self.start = time.perf_counter()
            return True

    env = make_vec_env("MountainCar-v0", n_envs=4, seed=seed, wrapper_class=Shaped)
    model = DQN("MlpPolicy", env, learning_rate=5e-4, buffer_size=100_000, learning_starts=10_000, batch_size=256,
                gamma=1.0, train_freq=1, gradient_steps=1, target_update_interval=4000, exploration_fraction=0.01,
                exploration_initial_eps=0.109, exploration_final_eps=0.109, policy_kwargs={"net_arch": [100, 50]},
                seed=seed, device="cpu")
    clock = Clock()
    model.learn(total_timesteps=10_000 + 4 * 200 + 4 * updates, callback=clock)
    return updates / (time.perf_counter() - clock.start)


def one_trainer_row(members: int, updates: int, device: str = "cpu") -> None:
    """Runs in a child process: prints seed-iterations/s and this process's peak RSS (MB)."""
    import resource

    from conftest import compose_config

    torch.set_num_threads(1)
    rate = trainer_loop(compose_config([*SETTINGS, f"num_seeds={members}", f"device={device}"]), updates)
    print(f"RESULT {members * rate} {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}")


def seeds_table(seeds: list[int], updates: int, with_sb3: bool, device: str = "cpu") -> None:
    """Every reference is measured just before and just after the trainer's row it divides, and the
    row uses their mean: this machine drifts (SB3 measured 402 updates/s at the start of one run
    and 259 at its end, 15 minutes later), so one reference at the start flattered the first rows."""
    from conftest import compose_config

    cfg = compose_config(SETTINGS)
    plain = partial(plain_loop, updates, 4, 4, 1, final_epsilon(cfg), fused=True)
    print("| num_seeds K | seed-iterations/s | plain loop, fused Adam (it/s, before / after) | / plain loop | "
          "compute floor, member-updates/s (before / after) | / floor | peak RSS (MB) |")
    print("|---|---|---|---|---|---|---|")
    for k in seeds:
        # the floor: 5 chunks of about 1.5 s, the median (as the trainer's rate is a median of intervals)
        references = {"plain": plain, "floor": partial(floor_rate, k, max(100, 3200 // k), device)}
        if with_sb3 and k == 1:
            references["sb3"] = partial(sb3_rate, updates)
        before = {name: measure() for name, measure in references.items()}
        rate, rss = trainer_row(k, updates, device)
        after = {name: measure() for name, measure in reversed(references.items())}
        p, f = ((before[n] + after[n]) / 2 for n in ("plain", "floor"))
        print(f"| {k} | {rate:.0f} | {p:.0f} ({before['plain']:.0f} / {after['plain']:.0f}) | {rate / p:.2f} | "
              f"{f:.0f} ({before['floor']:.0f} / {after['floor']:.0f}) | {rate / f:.2f} | {rss:.0f} |", flush=True)
        if "sb3" in references:
            print(f"SB3 2.9.2 DQN (one seed), before / after the K=1 row: {before['sb3']:.0f} / {after['sb3']:.0f} "
                  f"updates/s; K=1 / their mean: {rate / ((before['sb3'] + after['sb3']) / 2):.2f}", flush=True)


def sb3_pairs(pairs: int, updates: int) -> None:
    """SB3 and the trainer's K=1 row alternating (each K=1 row in its own process), for the issue's
    "K=1 at SB3's updates/s, measured alternating" bar."""
    before, ratios = sb3_rate(updates), []
    for _ in range(pairs):
        rate, _ = trainer_row(1, updates)
        after = sb3_rate(updates)
        ratios.append(rate / ((before + after) / 2))
        print(f"SB3 {before:.0f}, K=1 {rate:.0f}, SB3 {after:.0f} updates/s: K=1 / their mean {ratios[-1]:.2f}",
              flush=True)
        before = after
    print(f"K=1 / SB3: {', '.join(f'{r:.2f}' for r in ratios)} (median {statistics.median(ratios):.2f})")


def trainer_row(members: int, updates: int, device: str = "cpu") -> tuple[float, float]:
    """`one_trainer_row` in a process of its own: (seed-iterations/s, peak RSS in MB)."""
    import subprocess

    command = [sys.executable, __file__, "--one", str(members), "--updates", str(updates), "--device", device]
    out = subprocess.run(command, capture_output=True, text=True, check=True).stdout
    rate, rss = (float(x) for x in out.split("RESULT")[-1].split())
    return rate, rss


def floor_rate(members: int, iterations: int, device: str) -> float:
    """The compute floor in member-updates/s."""
    return members / floor_update(members, iterations, device=device, chunks=5)


def main() -> None:
    from conftest import compose_config

    parser = argparse.ArgumentParser()
    parser.add_argument("--updates", type=int, default=6000)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--also", nargs="*", default=[], metavar="OVERRIDES",
                        help='more rows, each one quoted string of overrides, e.g. "env.num_envs=32 '
                             'algo.frames_per_batch=32 algo.updates_per_batch=8" (the run length is --updates)')
    parser.add_argument("--seeds", type=int, nargs="*", help="the several-seeds table for these num_seeds")
    parser.add_argument("--sb3", action="store_true", help="with --seeds: add SB3's DQN (the bench extra)")
    parser.add_argument("--sb3-pairs", type=int, metavar="N", help="SB3 and the K=1 row alternating, N pairs")
    parser.add_argument("--device", default="cpu", help="with --seeds: the trainer's and the floor's device")
    parser.add_argument("--one", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    torch.set_num_threads(1)
    if args.one is not None:
        return one_trainer_row(args.one, args.updates, args.device)
    if args.sb3_pairs:
        return sb3_pairs(args.sb3_pairs, args.updates)
    if args.seeds:
        return seeds_table(args.seeds, args.updates, args.sb3, args.device)
    rows = {"defaults (algo=dqn env=mountaincar)": [], "experiment=mountaincar_dqn_tutorial":
            ["experiment=mountaincar_dqn_tutorial"], **{row: row.split() for row in args.also}}
    print("| config | copies x steps, updates | trainer (compile) | trainer (eager) | plain loop | "
          "plain loop, fused Adam | trainer / plain | trainer / plain fused |")
    print("|---|---|---|---|---|---|---|---|")
    for name, overrides in rows.items():
        cfg = compose_config([*overrides, *SETTINGS])
        n, f, u = cfg.env.num_envs, cfg.algo.frames_per_batch, cfg.algo.updates_per_batch
        epsilon = final_epsilon(cfg)
        for _ in range(args.repeats):
            plain = plain_loop(args.updates, n, f, u, epsilon, fused=False)
            plain_fused = plain_loop(args.updates, n, f, u, epsilon, fused=True)
            compiled = trainer_loop(compose_config([*overrides, *SETTINGS]), args.updates)
            eager = trainer_loop(compose_config([*overrides, *SETTINGS, "trainer.compile=false"]), args.updates)
            print(f"| {name} | {n} x {f // n}, {u} | {compiled:.0f} | {eager:.0f} | {plain:.0f} | {plain_fused:.0f} "
                  f"| {compiled / plain:.2f} | {compiled / plain_fused:.2f} |", flush=True)


if __name__ == "__main__":
    main()

"""Seed-updates per CPU-second of SAC's and TD3's gradient step (issue 29), three ways, each in its
own process, one thread, alternating:

- `rlpipe`: the trainer's update at `num_seeds=K`, as the loop runs it (`rlpipe.trainer.setup`,
  then the agent's replay draws and `run.update`: the compiled TorchRL loss, backward, one fused
  Adam over the members, the target update), on the env's tuned recipe;
- `plain`: a one-seed update of the same networks written in plain PyTorch as CleanRL writes it
  (sac_continuous_action.py, td3_continuous_action.py: `nn.Linear` MLPs, one Adam per network,
  Polyak targets, eager), on random rows of a tensor replay;
- `floor`: the bare stacked update of K members, the same maths with every layer's weights
  [K, out, in] and `baddbmm`, one fused Adam, eager: what the seed dimension's maths costs without
  TorchRL, TensorDict or the replay buffer.

The bar (issue 29): rlpipe's per-seed cost at K=3 and K=8 at most 1.1x the plain one-seed update,
i.e. rlpipe's seed-updates/CPU-s at least 1/1.1 of plain's.

    python benchmarks/offpolicy_update.py --algos sac td3 --seeds 1 3 8 --env halfcheetah --repeats 2
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import torch
from torch import nn

ROOT = Path(__file__).resolve().parents[1]
BATCH = 256


def _compose(algo: str, env: str, k: int, extra: list[str]):
    sys.path.insert(0, str(ROOT / "tests"))
    from conftest import compose_config

    return compose_config([f"algo={algo}", f"env={env}", f"num_seeds={k}", "trainer.progress_bar=false",
                           "algo.init_random_frames=1000", *extra])


def rlpipe_rate(algo: str, env: str, k: int, warmup: int, steps: int, extra: list[str]) -> float:
    from rlpipe.trainer import setup

    run = setup(_compose(algo, env, k, extra), Path(tempfile.mkdtemp()) / "run", resume=False, member_seeds=None)
    agent, batches = run.agent, iter(run.collector)
    while run.frames <= run.warmup_frames:  # the random warm-up fills the buffer
        batch = next(batches)
        run.frames += batch.numel()
        agent.replay_buffer.extend(batch)

    def updates(n: int) -> None:
        while n > 0:
            for minibatch in agent.minibatches(None):
                run.update(minibatch)
                n -= 1
                if n == 0:
                    return

    updates(warmup)  # compiles
    start = time.process_time()
    updates(steps)
    cpu = time.process_time() - start
    run.collector.shutdown()
    return k * steps / cpu


def _shapes(algo: str, env: str) -> tuple[int, int, list[int], list[int]]:
    from rlpipe.envs import make_env

    cfg = _compose(algo, env, 1, [])
    e = make_env(cfg.env, train=True, seed=0, num_envs=1)
    obs, act = int(e.observation_spec["observation"].shape[-1]), int(e.action_spec.shape[-1])
    e.close()
    return obs, act, list(cfg.algo.actor.num_cells), list(cfg.algo.critic.num_cells)


class Linear(nn.Module):
    """`nn.Linear` for K members at once (weight [K, out, in]); K=None: a plain `nn.Linear`."""

    def __init__(self, k: int | None, n_in: int, n_out: int):
        super().__init__()
        layers = [nn.Linear(n_in, n_out) for _ in range(k or 1)]
        if k is None:
            self.weight, self.bias = layers[0].weight, layers[0].bias
        else:
            self.weight = nn.Parameter(torch.stack([la.weight.detach() for la in layers]))
            self.bias = nn.Parameter(torch.stack([la.bias.detach() for la in layers]))
        self.k = k

    def forward(self, x):
        if self.k is None:
            return nn.functional.linear(x, self.weight, self.bias)
        return torch.baddbmm(self.bias.unsqueeze(1), x, self.weight.transpose(1, 2))


def _mlp(k, n_in, cells, n_out):
    layers, width = [], n_in
    for c in cells:
        layers += [Linear(k, width, c), nn.ReLU()]
        width = c
    return nn.Sequential(*layers, Linear(k, width, n_out))


def _polyak(online: nn.Module, target: nn.Module, tau: float) -> None:
    with torch.no_grad():
        torch._foreach_lerp_(list(target.parameters()), list(online.parameters()), tau)


def plain_rate(algo: str, env: str, k: int | None, warmup: int, steps: int) -> float:
    """CleanRL's update of the same networks: k=None one seed with one Adam per network (CleanRL's);
    k=K the stacked floor, one fused Adam."""
    import copy

    obs, act, actor_cells, critic_cells = _shapes(algo, env)
    members = k or 1
    replay = 20_000
    data = {"obs": torch.randn(members, replay, obs), "act": torch.rand(members, replay, act) * 2 - 1,
            "rew": torch.randn(members, replay, 1), "next": torch.randn(members, replay, obs),
            "done": (torch.rand(members, replay, 1) < 0.01).float()}
    gamma, tau = 0.99, 0.005
    actor = _mlp(k, obs, actor_cells, 2 * act if algo == "sac" else act)
    qs = nn.ModuleList([_mlp(k, obs + act, critic_cells, 1) for _ in range(2)])
    targets = copy.deepcopy(qs)
    target_actor = copy.deepcopy(actor)
    log_alpha = torch.zeros(members, 1, 1, requires_grad=True) if k else torch.zeros(1, requires_grad=True)
    fused = k is not None
    q_opt = torch.optim.Adam(qs.parameters(), lr=1e-3 if algo == "td3" else 3e-4, fused=fused)
    a_opt = torch.optim.Adam(actor.parameters(), lr=1e-3 if algo == "td3" else 3e-4, fused=fused)
    alpha_opt = torch.optim.Adam([log_alpha], lr=3e-4)

    def draw():
        idx = torch.randint(replay, (members, BATCH))
        rows = {key: torch.gather(v, 1, idx.unsqueeze(-1).expand(-1, -1, v.shape[-1])) for key, v in data.items()}
        return rows if k else {key: v[0] for key, v in rows.items()}

    def sample(o):  # tanh-Normal with the log-prob's tanh correction (CleanRL's)
        loc, raw = actor(o).chunk(2, -1)
        scale = nn.functional.softplus(raw + 0.5413) + 1e-4  # softplus biased to 1 at 0, as rlpipe's SAC
        u = loc + scale * torch.randn_like(loc)
        a = torch.tanh(u)
        logp = (torch.distributions.Normal(loc, scale).log_prob(u) - torch.log(1 - a.pow(2) + 1e-6)).sum(-1, True)
        return a, logp

    def q_values(nets, o, a):
        x = torch.cat([o, a], -1)
        return [q(x) for q in nets]

    n = 0

    def step():
        nonlocal n
        n += 1
        b = draw()
        with torch.no_grad():
            if algo == "sac":
                next_a, next_logp = sample(b["next"])
                v = torch.min(*q_values(targets, b["next"], next_a)) - log_alpha.exp() * next_logp
            else:
                noise = (torch.randn_like(b["act"]) * 0.2).clamp(-0.5, 0.5)
                next_a = (torch.tanh(target_actor(b["next"])) + noise).clamp(-1, 1)
                v = torch.min(*q_values(targets, b["next"], next_a))
            target = b["rew"] + gamma * (1 - b["done"]) * v
        q_loss = sum(((q - target) ** 2).mean() * members for q in q_values(qs, b["obs"], b["act"]))
        q_opt.zero_grad()
        q_loss.backward()
        q_opt.step()
        if algo == "sac":
            a, logp = sample(b["obs"])
            q = torch.min(*q_values(qs, b["obs"], a))
            a_loss = (log_alpha.exp().detach() * logp - q).mean() * members
            a_opt.zero_grad()
            a_loss.backward()
            a_opt.step()
            alpha_loss = -(log_alpha * (logp.detach() - act)).mean() * members
            alpha_opt.zero_grad()
            alpha_loss.backward()
            alpha_opt.step()
            _polyak(qs, targets, tau)
        elif n % 2 == 0:  # the delayed actor and targets (SB3's cycle)
            a_loss = -q_values(qs[:1], b["obs"], torch.tanh(actor(b["obs"])))[0].mean() * members
            a_opt.zero_grad()
            a_loss.backward()
            a_opt.step()
            _polyak(qs, targets, tau)
            _polyak(actor, target_actor, tau)

    for _ in range(warmup):
        step()
    start = time.process_time()
    for _ in range(steps):
        step()
    cpu = time.process_time() - start
    return members * steps / cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algos", nargs="+", default=["sac", "td3"])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 3, 8])
    parser.add_argument("--env", default="halfcheetah")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--warmup", type=int, default=60)
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--also", nargs="*", default=[], help="overrides for rlpipe's runs")
    parser.add_argument("--out", type=Path)
    parser.add_argument("--one", nargs=3, metavar=("SIDE", "ALGO", "K"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    torch.set_num_threads(1)
    if args.one:
        side, algo, k = args.one[0], args.one[1], int(args.one[2])
        if side == "rlpipe":
            rate = rlpipe_rate(algo, args.env, k, args.warmup, args.steps, args.also)
        else:
            rate = plain_rate(algo, args.env, None if side == "plain" else k, args.warmup, args.steps)
        print(f"RATE {rate:.3f}")
        return
    results: dict[tuple, list[float]] = {}
    for _ in range(args.repeats):
        for algo in args.algos:
            for side, k in [("plain", 1), *[(s, k) for k in args.seeds for s in ("rlpipe", "floor")]]:
                command = [sys.executable, __file__, "--env", args.env, "--warmup", str(args.warmup),
                           "--steps", str(args.steps), "--also", *args.also, "--one", side, algo, str(k)]
                proc = subprocess.run(command, capture_output=True, text=True)
                if proc.returncode != 0:
                    sys.exit(proc.stderr[-3000:])
                rate = float(proc.stdout.split("RATE")[-1])
                results.setdefault((algo, side, k), []).append(rate)
                print(f"{algo} {side} K={k}: {rate:.1f} seed-updates per CPU-second", flush=True)
    print("\n| algo | K | rlpipe (seed-updates/CPU-s) | plain one-seed | rlpipe / plain | stacked floor | "
          "rlpipe / floor |")
    print("|---|---|---|---|---|---|---|")
    for algo in args.algos:
        plain = statistics.median(results[(algo, "plain", 1)])
        for k in args.seeds:
            ours = statistics.median(results[(algo, "rlpipe", k)])
            floor = statistics.median(results[(algo, "floor", k)])
            print(f"| {algo} | {k} | {ours:.1f} | {plain:.1f} | {ours / plain:.2f} | {floor:.1f} | "
                  f"{ours / floor:.2f} |")
            if args.out:
                with open(args.out, "a") as f:
                    f.write(json.dumps({"algo": algo, "env": args.env, "k": k, "rlpipe": results[(algo, "rlpipe", k)],
                                        "plain": results[(algo, "plain", 1)], "floor": results[(algo, "floor", k)],
                                        "also": args.also}) + "\n")


if __name__ == "__main__":
    main()

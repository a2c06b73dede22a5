"""Cost of one replay draw, uniform against prioritized (issue 14), at 100k and 1M transitions per member.

    python benchmarks/replay_draws.py [--repeats 200] [--members 1 8] [--capacities 100000 1000000]
    python benchmarks/replay_draws.py --storages --members 1 8 32 --capacities 100000

`--storages`: uniform draws through the storage the trainer uses (`rlpipe.replay.TransitionStorage`,
rows gathered with `index_select`) against TorchRL's `LazyTensorStorage` holding the same rows.

One draw is what a DQN gradient step does with the buffer: `sample()` of 256 rows per member (the
sampler's indices, the storage's gather, TorchRL's bookkeeping), plus for prioritized replay the
`update_priority` of those rows. Uniform: TorchRL's `RandomSampler` (one member) or
`rlpipe.members.MemberSampler`; prioritized: `rlpipe.prioritized.PrioritizedMemberSampler`. All
timings in one process, alternating the samplers, one thread; the median of `--repeats`.
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch
from tensordict import TensorDict
from torchrl.envs import GymEnv

from rlpipe.prioritized import PrioritizedMemberSampler
from rlpipe.replay import TransitionStorage, transition_replay_buffer


def filled_buffer(capacity: int, members: int, prioritized: bool):
    sampler = PrioritizedMemberSampler(members, capacity * members, alpha=0.6, beta=0.4) if prioritized else None
    rb = transition_replay_buffer(capacity, 256, 1, members, "cpu", GymEnv("MountainCar-v0"), sampler=sampler)
    chunk = 1000  # rows per member per write
    for _ in range(capacity // chunk):
        n = chunk * members
        rb.extend(TensorDict({
            "observation": torch.randn(n, 2), "action": torch.randint(0, 3, (n,)),
            "next": {"observation": torch.randn(n, 2), "reward": -torch.ones(n, 1),
                     "terminated": torch.zeros(n, 1, dtype=torch.bool),
                     "truncated": torch.zeros(n, 1, dtype=torch.bool),
                     "done": torch.zeros(n, 1, dtype=torch.bool)}}, [n]))
    return rb


def draw_seconds(rb, prioritized: bool) -> float:
    start = time.perf_counter()
    batch = rb.sample()
    if prioritized:
        rb.update_priority(batch["index"], torch.rand(batch.shape[0]))
    return time.perf_counter() - start


def storages_table(capacities: list[int], members: list[int], repeats: int) -> None:
    from torchrl.data import LazyTensorStorage

    print("| transitions per member | members | TorchRL's LazyTensorStorage (us) | TransitionStorage (us) | ratio |")
    print("|---|---|---|---|---|")
    for capacity in capacities:
        for k in members:
            rb = filled_buffer(capacity, k, prioritized=False)
            ours = rb._storage
            assert isinstance(ours, TransitionStorage)
            torchrls = LazyTensorStorage(ours.max_size)
            torchrls.set(torch.arange(len(ours)), ours.get(slice(None)))
            torchrls._rng = ours._rng  # the sampler draws with the storage's generator
            times = {"torchrl": [], "ours": []}
            for _ in range(repeats):  # alternating, one buffer and sampler, only the storage swapped
                for name, storage in (("torchrl", torchrls), ("ours", ours)):
                    rb._storage = storage
                    times[name].append(draw_seconds(rb, prioritized=False))
            old, new = (statistics.median(times[n]) * 1e6 for n in ("torchrl", "ours"))
            print(f"| {capacity:,} | {k} | {old:.0f} | {new:.0f} | {new / old:.2f} |", flush=True)
            del rb, torchrls


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=200)
    parser.add_argument("--members", type=int, nargs="+", default=[1, 8])
    parser.add_argument("--capacities", type=int, nargs="+", default=[100_000, 1_000_000])
    parser.add_argument("--storages", action="store_true", help="TorchRL's storage against the trainer's")
    args = parser.parse_args()
    torch.set_num_threads(1)
    if args.storages:
        storages_table(args.capacities, args.members, args.repeats)
        return
    print("| transitions per member | members | uniform draw (us) | prioritized draw + update (us) | ratio |")
    print("|---|---|---|---|---|")
    for capacity in args.capacities:
        for members in args.members:
            buffers = {p: filled_buffer(capacity, members, p) for p in (False, True)}
            times = {False: [], True: []}
            for _ in range(args.repeats):  # alternating: both see the same machine noise
                for p, rb in buffers.items():
                    times[p].append(draw_seconds(rb, p))
            uniform, prioritized = (statistics.median(times[p]) * 1e6 for p in (False, True))
            print(f"| {capacity:,} | {members} | {uniform:.0f} | {prioritized:.0f} | {prioritized / uniform:.1f}x |",
                  flush=True)
            del buffers


if __name__ == "__main__":
    main()

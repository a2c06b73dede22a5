"""Cost of one replay draw, uniform against prioritized (issue 14), at 100k and 1M transitions per member.

    python benchmarks/replay_draws.py [--repeats 200] [--members 1 8] [--capacities 100000 1000000]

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

from rlpipe.prioritized import PrioritizedMemberSampler
from rlpipe.replay import transition_replay_buffer


def filled_buffer(capacity: int, members: int, prioritized: bool):
    sampler = PrioritizedMemberSampler(members, capacity * members, alpha=0.6, beta=0.4) if prioritized else None
    rb = transition_replay_buffer(capacity, 256, 1, members, "cpu", sampler=sampler)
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=200)
    parser.add_argument("--members", type=int, nargs="+", default=[1, 8])
    parser.add_argument("--capacities", type=int, nargs="+", default=[100_000, 1_000_000])
    args = parser.parse_args()
    torch.set_num_threads(1)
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

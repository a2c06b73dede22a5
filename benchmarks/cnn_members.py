"""The Nature CNN's forward and backward for K members (issue 30): stacked as one grouped
convolution per layer (`StackedNatureCNN`, the default), the same stacked weights computed member
by member (`mode="loop"`), and K separate `NatureCNN`s called one after another, on one thread.
Each row is the median of `--repeats` timings of `--steps` calls on a batch of `--batch` frames per
member ([4, 84, 84] uint8).

    python benchmarks/cnn_members.py --members 1 3 8 --batch 8 256
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import torch

from rlpipe.members import build_members
from rlpipe.networks import NatureCNN
from rlpipe.stacked import StackedNatureCNN


def timed(fn, steps: int, repeats: int) -> float:
    fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(steps):
            fn()
        times.append((time.perf_counter() - start) / steps)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--members", type=int, nargs="+", default=[1, 3, 8])
    parser.add_argument("--batch", type=int, nargs="+", default=[8, 256])
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--backward", action=argparse.BooleanOptionalAction, default=True)
    args = parser.parse_args()
    torch.set_num_threads(1)
    for batch in args.batch:
        for k in args.members:
            frames = torch.randint(0, 256, (k * batch, 4, 84, 84), dtype=torch.uint8)
            separate = [NatureCNN() for _ in range(k)]
            stacked = build_members(NatureCNN, list(range(k))) if k > 1 else None
            row = {"members": k, "batch": batch, "backward": args.backward}

            def run(forward, frames=frames):
                def call():
                    out = forward(frames)
                    if args.backward:
                        out.sum().backward()
                return call

            def each(frames, nets=separate):
                return torch.cat([net(f) for net, f in zip(nets, frames.chunk(len(nets)), strict=True)])

            row["separate_ms"] = 1e3 * timed(run(each), args.steps, args.repeats)
            if stacked is not None:
                for mode in ("grouped", "loop"):
                    StackedNatureCNN.mode = mode
                    row[f"{mode}_ms"] = 1e3 * timed(run(stacked), args.steps, args.repeats)
                StackedNatureCNN.mode = "loop"
            print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()

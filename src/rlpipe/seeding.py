"""Seeds: which stream each purpose draws from, and the RNG state a checkpoint carries.

Member k of a run has its own seed s (`cfg.seed + k`, or the list a caller gives). Every env a run
builds is seeded from s plus the offset of its purpose. The ranges overlap (eval s+1.., test s+2..,
validation s+4..; member k+1's copies start inside member k's): docs/guide/outputs.md says so, and
disjoint ranges would change every reported number. Training copies are seeded s, s + 1, ... as
Gymnasium's vector envs seed them, and worker w's copies start at s + w * env.num_envs.
"""

from __future__ import annotations

import random

import numpy as np
import torch

# The one table of per-purpose seed offsets (episode i of an evaluation is seeded s + offset + i).
SEED_OFFSETS = {
    "train": 0,  # the training copies (the collector's envs), and observation statistics' random steps
    "eval": 1,  # the periodic greedy evaluations
    "test": 2,  # the final evaluation the summary reports, and evaluate.py's default episodes
    "video": 3,  # trainer.video_every's filmed episodes
    "validation": 4,  # trainer.final_policy=validated's episodes, chosen on (seeds 4.. overlap the test seeds)
}


def purpose_seeds(seeds: list[int], purpose: str) -> list[int]:
    """Each member's first seed for `purpose` (a key of SEED_OFFSETS)."""
    return [s + SEED_OFFSETS[purpose] for s in seeds]


def seeds_of(seed: int, num_seeds: int) -> list[int]:
    """The members' seeds of `num_seeds=K`: seed .. seed + K - 1."""
    return [seed + k for k in range(num_seeds)]


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


def rng_state() -> dict:
    """torch, numpy and Python RNG states as tensors and plain values (loadable with weights_only)."""
    _, key, pos, has_gauss, cached = np.random.get_state()
    return {"torch": torch.get_rng_state(), "python": random.getstate(),
            "numpy": {"key": torch.from_numpy(key.astype(np.int64)), "pos": pos, "has_gauss": has_gauss,
                      "cached": cached}}


def set_rng_state(state: dict) -> None:
    torch.set_rng_state(state["torch"])
    random.setstate(state["python"])
    n = state["numpy"]
    np.random.set_state(("MT19937", n["key"].numpy().astype(np.uint32), n["pos"], n["has_gauss"], n["cached"]))

"""The env families, the one list of them: the first that claims an env config builds it."""

from __future__ import annotations

from rlpipe.envs import atari, gymnasium, mujoco, torch_native
from rlpipe.envs.family import EnvFamily

FAMILIES: list[EnvFamily] = [atari.FAMILY, torch_native.FAMILY, mujoco.FAMILY, gymnasium.FAMILY]


def family_of(cfg) -> EnvFamily:
    """The family of an env config (a DictConfig or an EnvConfig): the first in FAMILIES that claims it."""
    return next(f for f in FAMILIES if f.claims(cfg))

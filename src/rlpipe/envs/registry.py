"""The env families, the one list of them: the first that claims an env config builds it. A family
from outside the package (a test's toy env, a user's simulator) joins with `register`."""

from __future__ import annotations

from rlpipe.envs import atari, gymnasium, mujoco, torch_native
from rlpipe.envs.family import EnvFamily

FAMILIES: list[EnvFamily] = [atari.FAMILY, torch_native.FAMILY, mujoco.FAMILY, gymnasium.FAMILY]


def family_of(cfg) -> EnvFamily:
    """The family of an env config (a DictConfig or an EnvConfig): the first in FAMILIES that claims it."""
    return next(f for f in FAMILIES if f.claims(cfg))


def register(family: EnvFamily) -> None:
    """Adds a family from outside this package, asked before the others (the Gymnasium family
    claims every config the others leave)."""
    if any(f.name == family.name for f in FAMILIES):
        raise ValueError(f"an env family named {family.name!r} is registered already")
    FAMILIES.insert(0, family)

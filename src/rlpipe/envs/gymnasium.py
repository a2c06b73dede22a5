"""Gymnasium's envs through TorchRL (classic control, Box2D, any registered id): the base family."""

from __future__ import annotations

from rlpipe.envs.family import EnvFamily

FAMILY = EnvFamily()

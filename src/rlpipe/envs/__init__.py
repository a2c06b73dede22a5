"""Environments, one module per family (rlpipe/envs/family.py says what a family brings): Gymnasium's
(`gymnasium`), the torch-native classic-control ports (`torch_native`), MuJoCo (`mujoco`) and Atari
(`atari`). `registry.FAMILIES` is their one list; `build.make_env` builds any of them with the
training-only transforms (`transforms`) that `conf/env/*.yaml` switch on and off. The names below
are the package's public ones (and the `_target_` of conf/env/mountaincar.yaml's shaping).
"""

from __future__ import annotations

from rlpipe.envs.build import (
    bounds_normalization,
    continuous_action_spec,
    is_discrete,
    make_env,
    observation_size,
)
from rlpipe.envs.keys import EnvKeys, env_keys
from rlpipe.envs.registry import FAMILIES, family_of
from rlpipe.envs.transforms import MountainCarShaping, TruncationAsTermination

__all__ = ["FAMILIES", "EnvKeys", "MountainCarShaping", "TruncationAsTermination", "bounds_normalization",
           "continuous_action_spec", "env_keys", "family_of", "is_discrete", "make_env", "observation_size"]

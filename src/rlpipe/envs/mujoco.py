"""Gymnasium's MuJoCo tasks (HalfCheetah-v5, ...): Gymnasium's envs (make_env casts their float64
observations for the float32 networks), MuJoCo's integration state saved for exact resume, and its warnings
routed (its v5 models' deprecation notice to debug logging, anything else as a Python warning)."""

from __future__ import annotations

import logging
import warnings

import gymnasium as gym
import numpy as np
import torch
from torchrl.envs import EnvBase

from rlpipe.envs.family import EnvFamily


class MuJoCo(EnvFamily):
    name = "mujoco"

    def claims(self, cfg) -> bool:
        try:
            entry_point = gym.spec(cfg.name).entry_point
        except gym.error.Error:  # not a Gymnasium id: the gymnasium family's rules say so
            return False
        return isinstance(entry_point, str) and entry_point.startswith("gymnasium.envs.mujoco")

    def base_env(self, cfg, num_envs: int, render_mode: str | None, device) -> EnvBase:
        route_warnings()
        return super().base_env(cfg, num_envs, render_mode, device)

    def copy_state(self, unwrapped) -> torch.Tensor:
        """`mj_getState(mjSTATE_INTEGRATION)`: time, qpos, qvel, actuator state, the solver's warm
        start, controls: everything mj_step reads, so the next step is the same step."""
        import mujoco

        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        state = np.empty(mujoco.mj_stateSize(unwrapped.model, spec), dtype=np.float64)
        mujoco.mj_getState(unwrapped.model, unwrapped.data, state, spec)
        return torch.from_numpy(state)

    def set_copy_state(self, unwrapped, state: torch.Tensor) -> None:
        import mujoco

        mujoco.mj_setState(unwrapped.model, unwrapped.data, state.numpy(), mujoco.mjtState.mjSTATE_INTEGRATION)
        mujoco.mj_forward(unwrapped.model, unwrapped.data)  # the derived quantities (positions, contacts) too


def route_warnings() -> None:
    """MuJoCo 4 prints, on every load of Gymnasium's v5 models, that their `settotalmass` compiler
    attribute is deprecated: once per env copy and again for every evaluation env. That one goes to
    debug logging; any other MuJoCo warning (an unstable simulation's) becomes a Python warning."""
    import mujoco

    def route(message: str) -> None:
        if "'settotalmass' is deprecated" in message:
            logging.getLogger(__name__).debug("MuJoCo: %s", message)
        else:
            warnings.warn(f"MuJoCo: {message}", RuntimeWarning, stacklevel=2)

    mujoco.set_mju_user_warning(route)


FAMILY = MuJoCo()

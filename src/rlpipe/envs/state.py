"""Exact resume for environments whose simulator state is plain numbers: Gymnasium's classic
control (MountainCar, CartPole keep it in `unwrapped.state`) and MuJoCo (its integration state).

Gymnasium has no API to save an env mid-episode, so this reads what those envs keep: the state
(classic control's vector; MuJoCo's `mj_getState(mjSTATE_INTEGRATION)`: time, qpos, qvel, actuator
state, the solver's warm start, controls), the RNG (`np_random`), the time-limit and order-enforcing
counters, and the in-process collector's carried tensordict. Envs without such a state (Box2D's
LunarLander) and worker-process collectors are not covered: on resume they start new episodes.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import torch
from tensordict import TensorDict
from torchrl.envs import EnvBase

from rlpipe.torch_envs import ClassicControlEnv

COUNTERS = ("_elapsed_steps", "_has_reset", "steps_beyond_terminated")  # TimeLimit, OrderEnforcing, CartPole


def _gym_envs(env: EnvBase) -> list:
    """The Gymnasium env(s) under a TorchRL env: one, or each copy of a SyncVectorEnv."""
    gym_env = env.base_env._env
    return list(gym_env.envs) if hasattr(gym_env, "envs") else [gym_env]


def _layers(gym_env) -> list:
    layers = [gym_env]
    while hasattr(layers[-1], "env"):
        layers.append(layers[-1].env)
    return layers


def _is_mujoco(unwrapped) -> bool:
    return hasattr(unwrapped, "model") and hasattr(unwrapped, "data") and hasattr(unwrapped, "set_state")


def _mujoco_state(unwrapped) -> torch.Tensor:
    import mujoco

    spec = mujoco.mjtState.mjSTATE_INTEGRATION  # everything mj_step reads: the next step is the same step
    state = np.empty(mujoco.mj_stateSize(unwrapped.model, spec), dtype=np.float64)
    mujoco.mj_getState(unwrapped.model, unwrapped.data, state, spec)
    return torch.from_numpy(state)


def _set_mujoco_state(unwrapped, state: torch.Tensor) -> None:
    import mujoco

    mujoco.mj_setState(unwrapped.model, unwrapped.data, state.numpy(), mujoco.mjtState.mjSTATE_INTEGRATION)
    mujoco.mj_forward(unwrapped.model, unwrapped.data)  # the derived quantities (positions, contacts) too


def snapshot(env: EnvBase) -> list[dict[str, Any]] | dict[str, Any] | None:
    """Each copy's state, RNG and counters, or None where an env keeps no plain state."""
    if isinstance(env.base_env, ClassicControlEnv):  # env.backend=torch: the env saves itself
        return env.base_env.snapshot()
    copies = []
    for gym_env in _gym_envs(env):
        unwrapped = gym_env.unwrapped
        if _is_mujoco(unwrapped):
            state = _mujoco_state(unwrapped)
        elif getattr(unwrapped, "state", None) is not None:
            # In its own dtype: MountainCarContinuous steps in float32, MountainCar in float64, and a
            # float32 state restored as float64 steps differently (seen: weights 1e-9 apart after resume).
            state = torch.as_tensor(np.array(unwrapped.state))
        else:
            return None
        copies.append({
            "state": state,
            "rng": json.dumps(unwrapped.np_random.bit_generator.state),  # 128-bit ints: kept as text
            "counters": [{k: getattr(layer, k) for k in COUNTERS if k in vars(layer)} for layer in _layers(gym_env)],
        })
    return copies


def restore(env: EnvBase, copies: list[dict[str, Any]] | dict[str, Any]) -> None:
    if isinstance(env.base_env, ClassicControlEnv):
        env.base_env.restore(copies)
        return
    for gym_env, saved in zip(_gym_envs(env), copies, strict=True):
        unwrapped = gym_env.unwrapped
        if _is_mujoco(unwrapped):
            _set_mujoco_state(unwrapped, saved["state"])
        else:
            unwrapped.state = saved["state"].numpy().copy()
        unwrapped.np_random.bit_generator.state = json.loads(saved["rng"])
        for layer, counters in zip(_layers(gym_env), saved["counters"], strict=True):
            for key, value in counters.items():
                setattr(layer, key, value)


def collector_snapshot(collector, eval_env: EnvBase) -> dict[str, Any] | None:
    """What an in-process collector and the eval env need to continue exactly; None otherwise."""
    carrier = getattr(collector, "_carrier", None)  # the collector's current step (private in TorchRL)
    if carrier is None or not hasattr(collector, "env"):
        return None
    train, evaluation = snapshot(collector.env), snapshot(eval_env)
    if train is None or evaluation is None:
        return None
    return {"train": train, "eval": evaluation, "carrier": carrier.to_dict(), "batch_size": list(carrier.batch_size)}


def collector_restore(collector, eval_env: EnvBase, saved: dict[str, Any]) -> None:
    restore(collector.env, saved["train"])
    restore(eval_env, saved["eval"])
    collector._carrier.update(TensorDict(saved["carrier"], batch_size=saved["batch_size"]))

"""An env family: what one kind of environment (Gymnasium's, the torch-native ports, MuJoCo, Atari)
brings to the pipeline, so that the trainer, selection and evaluation ask the family and import
none by name. `rlpipe.envs.family(cfg)` picks the first family in `rlpipe.envs.FAMILIES` that
claims an env config; a new family is one module with its `FAMILY` and one line there.

The base class is Gymnasium's own behaviour: one `gym.make` per copy, several copies in a
synchronous vector env, and exact resume wherever a copy keeps its simulator state as plain numbers.
"""

from __future__ import annotations

import json
from functools import partial
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from torchrl.envs import EnvBase, GymEnv, GymWrapper, Transform

from rlpipe.errors import AgentLoadError, ConfigError

COUNTERS = ("_elapsed_steps", "_has_reset", "steps_beyond_terminated")  # TimeLimit, OrderEnforcing, CartPole


class EnvFamily:
    name = "gymnasium"

    def claims(self, cfg) -> bool:
        """Whether an env config (a DictConfig or an EnvConfig) is this family's."""
        return True

    def rules(self, cfg, prefix: str) -> None:
        """The family's config checks, before anything is built (schema.EnvConfig.rules calls them)."""
        gymnasium_id_check(cfg.name, f"{prefix}name")

    # Building -------------------------------------------------------------------------------------
    def gym_env(self, cfg, render_mode: str | None) -> gym.Env:
        """One copy, as Gymnasium makes it."""
        return gym.make(cfg.name, max_episode_steps=cfg.max_episode_steps, render_mode=render_mode,
                        **dict(cfg.get("kwargs") or {}))

    def base_env(self, cfg, num_envs: int, render_mode: str | None, device) -> EnvBase:
        """`num_envs` copies as one TorchRL env. Several copies step in one call: TorchRL's per-call
        cost, not the physics, dominates cheap envs, so a synchronous vector env amortises it.
        DISABLED autoreset lets TorchRL reset finished copies itself, so `next` always holds the
        true final observation."""
        if num_envs == 1:
            return GymEnv(cfg.name, categorical_action_encoding=True, max_episode_steps=cfg.max_episode_steps,
                          render_mode=render_mode, **dict(cfg.get("kwargs") or {}))
        vector = gym.vector.SyncVectorEnv([partial(self.gym_env, cfg, render_mode)] * num_envs,
                                          autoreset_mode=gym.vector.AutoresetMode.DISABLED)
        return GymWrapper(vector, categorical_action_encoding=True)

    def transforms(self, cfg, base: EnvBase, train: bool, copies: int) -> list[Transform]:
        """The family's own TorchRL transforms, after the shared ones (rlpipe.envs.build.make_env)."""
        return []

    # Hooks into the agent and the run -------------------------------------------------------------
    def prepare_agent(self, agent, train_env: EnvBase) -> None:
        """Called once the agent is built for a training env of this family (Atari: its end-of-life keys)."""

    def summary_extras(self, cfg, final_return: float) -> dict:
        """Entries a member's summary.json adds for this family (Atari: the human-normalised return)."""
        return {}

    def report_extras(self, cfg, report: dict, sticky_actions: bool) -> dict:
        """Entries an evaluation report adds for this family (Atari: its lengths in frames)."""
        return {}

    def deployment_metadata(self, cfg) -> dict[str, str]:
        """What an exported policy's user must do before its graph (src/export.py's metadata)."""
        return {}

    def frames_label(self, cfg) -> str:
        """What a trainer frame is, for a curve's x axis."""
        return "Frames"

    def sticky(self, cfg):
        """The env config with sticky actions (an evaluation column), where the family has them."""
        raise AgentLoadError(f"sticky_actions=true: an Atari run's option; this run's env is {cfg.name}")

    # Exact resume ---------------------------------------------------------------------------------
    def copy_state(self, unwrapped) -> torch.Tensor | None:
        """One copy's simulator state as a tensor, or None where the copy keeps no plain state."""
        if getattr(unwrapped, "state", None) is None:
            return None
        # In its own dtype: MountainCarContinuous steps in float32, MountainCar in float64, and a
        # float32 state restored as float64 steps differently.
        return torch.as_tensor(np.array(unwrapped.state))

    def set_copy_state(self, unwrapped, state: torch.Tensor) -> None:
        unwrapped.state = state.numpy().copy()

    def snapshot(self, env: EnvBase) -> list[dict[str, Any]] | None:
        """Each copy's state, RNG and counters, or None where a copy keeps no plain state (Box2D's
        LunarLander: on resume such envs start new episodes)."""
        copies = []
        for gym_env in _gym_envs(env):
            state = self.copy_state(gym_env.unwrapped)
            if state is None:
                return None
            copies.append({
                "state": state,
                "rng": json.dumps(gym_env.unwrapped.np_random.bit_generator.state),  # 128-bit ints: kept as text
                "counters": [{k: getattr(layer, k) for k in COUNTERS if k in vars(layer)}
                             for layer in _layers(gym_env)],
            })
        return copies

    def restore(self, env: EnvBase, copies: list[dict[str, Any]]) -> None:
        for gym_env, saved in zip(_gym_envs(env), copies, strict=True):
            self.set_copy_state(gym_env.unwrapped, saved["state"])
            gym_env.unwrapped.np_random.bit_generator.state = json.loads(saved["rng"])
            for layer, counters in zip(_layers(gym_env), saved["counters"], strict=True):
                for key, value in counters.items():
                    setattr(layer, key, value)


def _gym_envs(env: EnvBase) -> list:
    """The Gymnasium env(s) under a TorchRL env: one, or each copy of a SyncVectorEnv."""
    gym_env = env.base_env._env
    return list(gym_env.envs) if hasattr(gym_env, "envs") else [gym_env]


def _layers(gym_env) -> list:
    layers = [gym_env]
    while hasattr(layers[-1], "env"):
        layers.append(layers[-1].env)
    return layers


def gymnasium_id_check(name: str, key: str) -> None:
    """One line for an id Gymnasium does not know (with its "did you mean") or whose simulator is not
    installed (MuJoCo, Box2D: Gymnasium names the pip extra), before anything is built. A user's env
    is `module:EnvId-v0`, as `gym.make` takes it: the module, which registers the id, is imported first."""
    import importlib

    import gymnasium as gym
    from gymnasium.envs.registration import load_env_creator

    module, _, env_id = name.rpartition(":")
    if module:
        try:
            importlib.import_module(module)
        except ImportError as e:
            raise ConfigError(f"{key}={name!r}: its module {module!r} does not import ({e})") from None
    try:
        entry_point = gym.spec(env_id).entry_point
        if isinstance(entry_point, str):
            load_env_creator(entry_point)  # imports the env's module: mujoco, Box2D
    except gym.error.DependencyNotInstalled as e:
        raise ConfigError(f"{key}={name!r} needs a simulator that is not installed: {e}") from None
    except gym.error.Error as e:  # NameNotFound, VersionNotFound, DeprecatedEnv, ...
        raise ConfigError(f"{key}={name!r} is not a Gymnasium env here: {e}") from None


FAMILY = EnvFamily()

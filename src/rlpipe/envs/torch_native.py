"""`env.backend=torch`: the classic-control envs ported to torch (rlpipe/torch_envs.py), every copy
stepped in one batched call; they save and restore their own state. Rendering (videos) goes
through Gymnasium's env of the same id."""

from __future__ import annotations

from torchrl.envs import EnvBase

from rlpipe.envs import gymnasium
from rlpipe.envs.family import EnvFamily
from rlpipe.errors import ConfigError
from rlpipe.torch_envs import TORCH_ENVS, ClassicControlEnv


class TorchNative(EnvFamily):
    name = "torch"

    def claims(self, cfg) -> bool:
        return getattr(cfg, "backend", "gymnasium") == "torch"

    def rules(self, cfg, prefix: str) -> None:
        """Its name is checked when the env is built (TORCH_ENVS lists the ports)."""

    def base_env(self, cfg, num_envs: int, render_mode: str | None, device) -> EnvBase:
        if render_mode is not None:
            return gymnasium.FAMILY.base_env(cfg, num_envs, render_mode, device)
        if cfg.name not in TORCH_ENVS:
            raise ConfigError(f"env.backend=torch: {cfg.name} has no torch port (those with one: "
                              f"{', '.join(TORCH_ENVS)}); use env.backend=gymnasium")
        return TORCH_ENVS[cfg.name](num_envs=num_envs, max_episode_steps=cfg.max_episode_steps,
                                    device=device or "cpu", **dict(cfg.get("kwargs") or {}))

    def snapshot(self, env: EnvBase):
        if not isinstance(env.base_env, ClassicControlEnv):  # a rendering env: Gymnasium's
            return gymnasium.FAMILY.snapshot(env)
        return env.base_env.snapshot()

    def restore(self, env: EnvBase, saved) -> None:
        if not isinstance(env.base_env, ClassicControlEnv):
            return gymnasium.FAMILY.restore(env, saved)
        env.base_env.restore(saved)


FAMILY = TorchNative()

"""Videos of whole episodes: only the env that records renders (rgb_array rendering slows
LunarLander's stepping ~4x even when no frame is taken, so training and eval envs never render)."""

from __future__ import annotations

import importlib
import os
from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig
from torchrl.envs import ExplorationType, set_exploration_type
from torchrl.record import PixelRenderTransform

from rlpipe.envs import env_keys, make_env
from rlpipe.errors import ConfigError
from rlpipe.evaluation import random_policy

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")  # headless rgb_array rendering: no display, no SDL warnings
if not os.environ.get("DISPLAY"):
    # MuJoCo without a display: EGL (Mesa's libEGL, as Debian's libegl1 + libegl-mesa0 give it). Gymnasium
    # tries GLFW first, whose context then fails in `mjr_makeContext`; read when the first renderer is made.
    os.environ.setdefault("MUJOCO_GL", "egl")


def write_video(path: Path, frames: list[np.ndarray], fps: int, gif: bool = False) -> Path:
    """An MP4 (imageio with the imageio-ffmpeg wheel), or a GIF beside it where MP4 cannot be written
    (or where `gif` asks for one: small previews)."""
    import imageio.v2 as imageio

    path.parent.mkdir(parents=True, exist_ok=True)
    if gif:
        imageio.mimwrite(path.with_suffix(".gif"), frames, duration=1000 / fps, loop=0)
        return path.with_suffix(".gif")
    try:
        # ffmpeg's encoder wants sizes divisible by 16: imageio pads (600x400 -> 608x400).
        imageio.mimwrite(path.with_suffix(".mp4"), frames, fps=fps, macro_block_size=16)
        return path.with_suffix(".mp4")
    except (ImportError, RuntimeError, OSError) as err:  # no ffmpeg binary / codec on this machine
        print(f"MP4 not written ({err}); writing a GIF instead")
        path.with_suffix(".mp4").unlink(missing_ok=True)
        imageio.mimwrite(path.with_suffix(".gif"), frames, duration=1000 / fps, loop=0)
        return path.with_suffix(".gif")


def check_mujoco_rendering(env_id: str) -> None:
    """One line where a MuJoCo env cannot render here (its OpenGL library missing), before any episode
    runs: the loader's errors differ by backend (PyOpenGL's NullFunctionError, ImportError, ...)."""
    import gymnasium as gym

    entry_point = gym.spec(env_id).entry_point
    backend = os.environ.get("MUJOCO_GL")
    if not (isinstance(entry_point, str) and entry_point.startswith("gymnasium.envs.mujoco")) or \
            backend not in ("egl", "osmesa"):
        return
    try:
        context = importlib.import_module(f"mujoco.{backend}").GLContext(16, 16)
        context.free()
    except Exception as err:  # noqa: BLE001 (any loader failure means the same to the user)
        need = "libegl1 libegl-mesa0" if backend == "egl" else "libosmesa6"
        raise ConfigError(f"{env_id} cannot render here: MuJoCo's MUJOCO_GL={backend} backend failed "
                          f"({type(err).__name__}: {str(err).splitlines()[0] if str(err) else ''}); "
                          f"install its library (Debian/Ubuntu: apt-get install {need})") from None


@torch.no_grad()
def record_episodes(env_cfg: DictConfig, policy, path: Path, *, episodes: int, seed: int,
                    policy_transforms=None, fps: int = 30, frame_step: int = 1, downscale: int = 1,
                    gif: bool = False) -> dict:
    """Renders `episodes` deterministic episodes of `policy` (or a uniform random one for
    policy=None) on the unshaped env into one video; returns its path, frame count and returns.
    `frame_step` keeps every n-th frame and `downscale` every n-th pixel (small previews)."""
    check_mujoco_rendering(env_cfg.name)
    device = next((p.device for p in policy.parameters()), None) if policy is not None else None
    env = make_env(env_cfg, train=False, seed=seed, num_envs=1, render_mode="rgb_array",
                   policy_transforms=policy_transforms, device=device)
    # MuJoCo renders a flipped view (negative strides), which a tensor cannot hold: copied contiguous.
    env.append_transform(PixelRenderTransform(out_keys=["pixels"], preproc=np.ascontiguousarray))
    actor = random_policy(env) if policy is None else policy
    frames, returns, reward = [], [], env_keys(env).next(env.reward_key)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        for _ in range(episodes):
            rollout = env.rollout(env_cfg.max_episode_steps, actor)  # resets first, stops at the episode's end
            frames += [rollout["pixels"][0].cpu().numpy(), *rollout["next", "pixels"].cpu().numpy()]
            returns.append(rollout[reward].sum().item())
    env.close()
    frames = [f[::downscale, ::downscale] for f in frames[::frame_step]]
    written = write_video(path, frames, fps, gif=gif)
    return {"path": str(written), "frames": len(frames), "returns": returns}

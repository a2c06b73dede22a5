"""Every shipped agent exported in both formats and its ONNX file played without torch: each agent
is exported to ONNX and pt2 (src/export.py's check on 1,000 observations), then its model.onnx
plays `--episodes` episodes on unseen seeds in a process that cannot import torch or rlpipe
(Gymnasium and onnxruntime only: the Deploy page's example, with Gymnasium's Atari preprocessing
for Pong), beside src/evaluate.py's episodes on the same seeds.

    python benchmarks/export_shipped.py                       # all agents: benchmarks/results/export/
    python benchmarks/export_shipped.py --agents sac_pendulum --episodes 2 --out /tmp/export   # a short run
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
FIRST_SEED = 20_000  # unseen: the shipped cards' episodes are seeds 1000-1099 or the run's seed + 2

# The torch-free player: the Deploy page's loop, and for Atari the preprocessing the pipeline's
# Atari family applies before the graph's frame stack (rlpipe/envs/atari.py, FireReset copied).
PLAYER = r'''
import json, sys
import gymnasium as gym, numpy as np, onnxruntime

model, episodes, seed = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
session = onnxruntime.InferenceSession(model, providers=["CPUExecutionProvider"])
meta = session.get_modelmeta().custom_metadata_map
atari = json.loads(meta.get("atari", "null"))


class FireReset(gym.Wrapper):
    def __init__(self, env):
        super().__init__(env)
        meanings = env.unwrapped.get_action_meanings()
        self.active, self.lives = len(meanings) >= 3 and meanings[1] == "FIRE", 0

    def _fire(self, obs, reward, terminated, truncated, info):
        for action in (1, 2):
            if terminated or truncated:
                break
            obs, r, terminated, truncated, info = self.env.step(action)
            reward += r
        self.lives = self.env.unwrapped.ale.lives()
        return obs, reward, terminated, truncated, info

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        if not self.active:
            return obs, info
        obs, _, terminated, truncated, info = self._fire(obs, 0.0, False, False, info)
        if terminated or truncated:
            obs, info = self.env.reset(**kwargs)
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if self.active:
            lives = self.env.unwrapped.ale.lives()
            if 0 < lives < self.lives:
                return self._fire(obs, reward, terminated, truncated, info)
            self.lives = lives
        return obs, reward, terminated, truncated, info


def make():
    kwargs = json.loads(meta["env_kwargs"])
    if atari is None:
        return gym.make(meta["env_id"], max_episode_steps=int(meta["max_episode_steps"]), **kwargs)
    import ale_py
    gym.register_envs(ale_py)
    env = gym.make(atari["id"], max_episode_steps=int(meta["max_episode_steps"]) * atari["frame_skip"],
                   **{"obs_type": "grayscale", **kwargs})
    env = gym.wrappers.AtariPreprocessing(env, noop_max=atari["noop_max"], frame_skip=atari["frame_skip"],
                                          screen_size=atari["screen_size"], terminal_on_life_loss=False,
                                          grayscale_obs=True, grayscale_newaxis=False, scale_obs=False)
    env = FireReset(env) if atari["fire_reset"] else env
    return gym.wrappers.FrameStackObservation(env, atari["frame_stack"])


env, returns = make(), []
for episode in range(episodes):
    env.reset(seed=seed + episode)  # seeded as src/evaluate.py seeds its episode i: its next reset starts it
    observation, _ = env.reset()
    total, done = 0.0, False
    while not done:
        x = np.asarray(observation)[None]
        action = session.run(None, {"observation": x if x.dtype == np.uint8 else x.astype(np.float32)})[0][0]
        observation, reward, terminated, truncated, _ = env.step(action)
        total, done = total + float(reward), terminated or truncated
    returns.append(total)
print(json.dumps(returns))
'''
BLOCK = "import sys, runpy; sys.modules.update(torch=None, rlpipe=None); sys.argv = sys.argv[1:]; " \
        "runpy.run_path(sys.argv[0], run_name='__main__')"


def play_without_torch(model: Path, episodes: int, seed: int, workdir: Path) -> list[float]:
    player = workdir / "player.py"
    player.write_text(PLAYER)
    done = subprocess.run([sys.executable, "-c", BLOCK, str(player), str(model), str(episodes), str(seed)],
                          capture_output=True, text=True, check=True)
    return json.loads(done.stdout)


def episode_differences(played: list[float], evaluated: list[float]) -> list[float]:
    """evaluate.py reports float32 returns: the player's float64 sums are compared as float32."""
    return [abs(float(np.float32(a)) - b) for a, b in zip(played, evaluated, strict=True)]


def rescore(path: Path) -> None:
    """Recomputes a written row's episode differences from the returns it holds (its files named
    without their directory)."""
    row = json.loads(path.read_text())
    for check in row["data"]["checks"].values():
        check["file"] = Path(check["file"]).name
    diffs = episode_differences(row["data"]["onnx_returns"], row["data"]["evaluate_returns"])
    row["values"]["largest episode difference"] = f"{max(diffs):.3g}"
    row["data"]["identical"] = max(diffs) == 0.0
    path.write_text(json.dumps(row, indent=2) + "\n")


def agent_row(name: str, episodes: int, workdir: Path) -> dict:
    import rlpipe

    checks = {fmt: rlpipe.export(pretrained=name, format=fmt, out=workdir / name / fmt, overwrite=True)
              for fmt in ("onnx", "pt2")}
    model = Path(checks["onnx"]["file"])
    played = play_without_torch(model, episodes, FIRST_SEED, workdir)
    evaluated = rlpipe.evaluate(pretrained=name, episodes=episodes, seed=FIRST_SEED, out=workdir / name)
    diffs = episode_differences(played, evaluated["returns"])
    discrete = "max_abs_difference" not in checks["onnx"]

    def agreement(check: dict) -> str:
        return (f"{check['differing_actions']} differ ({check['near_ties']} near-ties)" if discrete
                else f"max {check['max_abs_difference']:.1e}")

    for check in checks.values():  # the file as the row names it: no path of this machine
        check["file"] = Path(check["file"]).name
    return {
        "values": {"agent": f"`{name}`", "ONNX check": agreement(checks["onnx"]), "pt2 check": agreement(checks["pt2"]),
                   f"evaluate.py, {episodes} episodes": f"{evaluated['mean']:.1f} +- {evaluated['std']:.1f}",
                   "ONNX without torch": f"{sum(played) / len(played):.1f}",
                   "largest episode difference": f"{max(diffs):.3g}"},
        "data": {"checks": checks, "onnx_returns": played, "evaluate_returns": evaluated["returns"],
                 "episode_seeds": list(range(FIRST_SEED, FIRST_SEED + episodes)), "identical": max(diffs) == 0.0},
    }


def main() -> None:
    from rlpipe.saved_agents import pretrained_names

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", nargs="*", default=pretrained_names())
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "export")
    parser.add_argument("--rescore", action="store_true", help="recompute the written rows' differences only")
    args = parser.parse_args()
    if args.rescore:
        for name in args.agents:
            rescore(args.out / f"{name}.json")
        return
    commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        for order, name in enumerate(args.agents):
            row = agent_row(name, args.episodes, Path(tmp))
            row.update({"table": "export", "row": name, "order": order, "command": " ".join(sys.argv),
                        "commit": commit, "machine": "2-core AMD EPYC CPU box (AVX2, no AVX-512, no GPU), torch "
                        "2.13.0+cpu, onnxruntime (CPU)", "tuned_on_these_seeds": False,
                        "date": subprocess.run(["date", "+%F"], capture_output=True, text=True).stdout.strip()})
            (args.out / f"{name}.json").write_text(json.dumps(row, indent=2) + "\n")
            print(f"{name}: {row['values']}", flush=True)


if __name__ == "__main__":
    main()

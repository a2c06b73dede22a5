"""Writes src/rlpipe/reference_scores.json: each env config's random and reference scores, with which
rlpipe.statistics.normalise puts returns of different envs on one scale (random = 0, reference = 1).

- random: the mean return of the uniform random policy over 100 episodes (seeds 0..99) of the env as
  the pipeline evaluates it (rlpipe.evaluation.random_policy, the unshaped evaluation env), measured
  here by this script;
- reference: the return at which Gymnasium's registry counts the task as solved (the env spec's
  `reward_threshold`, gymnasium 1.4.0); null where the registry gives none (Pendulum-v1).

    python benchmarks/reference_scores.py
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import gymnasium as gym
import torch
from omegaconf import OmegaConf

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from conftest import compose_config  # noqa: E402
from rlpipe.envs import make_env  # noqa: E402
from rlpipe.evaluation import episode_returns, random_policy  # noqa: E402
from rlpipe.statistics import REFERENCE_SCORES, score_key  # noqa: E402

EPISODES = 100


def main() -> None:
    torch.set_num_threads(1)
    scores = {}
    for path in sorted((ROOT / "conf" / "env").glob("*.yaml")):
        env_cfg = compose_config([f"env={path.stem}"]).env
        key = score_key(env_cfg.name, OmegaConf.to_container(env_cfg.kwargs))
        env = make_env(env_cfg, train=False, seed=0, num_envs=EPISODES)
        torch.manual_seed(0)
        returns = episode_returns(env, random_policy(env), env_cfg.max_episode_steps)
        env.close()
        threshold = gym.spec(env_cfg.name).reward_threshold
        scores[key] = {"random": round(returns.mean().item(), 2), "random_std": round(returns.std().item(), 2),
                       "reference": None if threshold is None else float(threshold), "env_config": path.stem}
        print(f"{key}: random {scores[key]['random']} +- {scores[key]['random_std']}, reference {threshold}",
              flush=True)
    REFERENCE_SCORES.write_text(json.dumps({
        "about": __doc__.split("\n\n")[0].replace("\n", " "),
        "random": f"uniform random policy, mean of {EPISODES} episodes (seeds 0..{EPISODES - 1}), "
                  "measured by benchmarks/reference_scores.py",
        "reference": f"gymnasium {gym.__version__} registry: EnvSpec.reward_threshold (the return at which the "
                     "env counts as solved)",
        "scores": scores}, indent=2) + "\n")


if __name__ == "__main__":
    main()

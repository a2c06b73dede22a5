"""Stable-Baselines3 on the same frames, one seed, for the PPO/SAC wall-time comparison
(docs/algorithms/ppo.md and docs/algorithms/sac.md, "Learning"): RL Zoo's hyperparameters
(hyperparams/ppo.yml, sac.yml) as the tuned configs here use them (no gSDE, except Zoo's SAC
MountainCarContinuous, run as Zoo runs it), one torch thread, then 100 deterministic episodes.

    pip install -e ".[bench]"
    python benchmarks/sb3_reference.py ppo_cartpole ppo_pendulum sac_pendulum [--seed 0]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

PAIRS = {  # name: (algo, env id, n_envs, frames, kwargs)
    "ppo_cartpole": ("ppo", "CartPole-v1", 8, 100_000,
                     dict(n_steps=32, batch_size=256, gae_lambda=0.8, gamma=0.98, n_epochs=20, ent_coef=0.0,
                          learning_rate=lambda p: 1e-3 * p, clip_range=lambda p: 0.2 * p)),
    "ppo_pendulum": ("ppo", "Pendulum-v1", 4, 200_704,
                     dict(n_steps=1024, gae_lambda=0.95, gamma=0.9, n_epochs=10, ent_coef=0.0, learning_rate=1e-3,
                          clip_range=0.2)),
    "sac_pendulum": ("sac", "Pendulum-v1", 1, 20_000, dict(learning_rate=1e-3)),
    # Zoo's own recipe, gSDE included (the tuned config here replaces gSDE by OU noise), on this run's 100k frames.
    "sac_mountaincar_continuous": ("sac", "MountainCarContinuous-v0", 1, 100_000,
                                   dict(learning_rate=3e-4, buffer_size=50_000, batch_size=512, ent_coef=0.1,
                                        train_freq=32, gradient_steps=32, gamma=0.9999, tau=0.01, learning_starts=0,
                                        use_sde=True, policy_kwargs=dict(log_std_init=-3.67, net_arch=[64, 64]))),
    "ppo_lunarlander_continuous": ("ppo", "LunarLanderContinuous-v3", 16, 999_424,
                                   dict(n_steps=1024, batch_size=64, gae_lambda=0.98, gamma=0.999, n_epochs=4,
                                        ent_coef=0.01)),
    "ppo_lunarlander": ("ppo", "LunarLander-v3", 16, 999_424,
                        dict(n_steps=1024, batch_size=64, gae_lambda=0.98, gamma=0.999, n_epochs=4, ent_coef=0.01)),
    # The tuned config's cut of Zoo's recipe: 64-64 networks, a 200k buffer, 300k frames (lr linear to 0 over them).
    "sac_lunarlander_continuous": ("sac", "LunarLanderContinuous-v3", 1, 300_000,
                                   dict(learning_rate=lambda p: 7.3e-4 * p, buffer_size=200_000, batch_size=256,
                                        gamma=0.99, tau=0.01, learning_starts=10_000,
                                        policy_kwargs=dict(net_arch=[64, 64]))),
}


def run(name: str, seed: int) -> None:
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.env_util import make_vec_env

    algo, env_id, n_envs, frames, kwargs = PAIRS[name]
    env_kwargs = {"continuous": True} if env_id.startswith("LunarLanderContinuous") else None
    env_id = "LunarLander-v3" if env_kwargs else env_id
    env = make_vec_env(env_id, n_envs=n_envs, seed=seed, env_kwargs=env_kwargs)
    model = (PPO if algo == "ppo" else SAC)("MlpPolicy", env, seed=seed, device="cpu", verbose=0, **kwargs)
    start = time.perf_counter()
    model.learn(frames)
    wall = time.perf_counter() - start
    from sb3_mujoco import evaluate  # benchmarks/ is on sys.path when a script in it runs

    returns = evaluate(model, env_id, seed, episodes=100, env_kwargs=env_kwargs)
    print(f"| SB3 {algo.upper()} {env_id} | {seed} | {np.mean(returns):.1f} +- {np.std(returns):.1f} | {frames:,} | "
          f"{wall / 60:.1f} |", flush=True)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("pairs", nargs="+", choices=sorted(PAIRS))
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)
    print("| SB3 2.9.2 | seed | return, 100 deterministic episodes | frames | wall time (min) |\n|---|---|---|---|---|")
    for pair in args.pairs:
        run(pair, args.seed)

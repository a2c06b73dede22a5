"""Stable-Baselines3 reference learning curves on Gymnasium's v5 MuJoCo tasks (docs/benchmarks.md, MuJoCo): RL
Zoo's hyperparameters (hyperparams/{sac,td3}.yml `mujoco-defaults`: SB3's defaults with
learning_starts 10,000, and for TD3 Gaussian action noise of std 0.1; hyperparams/ppo.yml's
Hopper-v3 entry for PPO, with its VecNormalize), one seed, one torch thread, a
greedy evaluation of 10 episodes every `--eval-every` env steps (episode i seeded seed + 2 + i, as
the pipeline's test episodes are), each appended as one JSON line to <out>/curve.jsonl as soon as it
is measured. A checkpoint (model and replay buffer, SB3's own files) every `--checkpoint-every`
steps lets `--resume` go on after a stop.

    pip install torch==2.13.0 "stable-baselines3==2.9.2" "gymnasium[mujoco]==1.4.0"
    python benchmarks/sb3_mujoco.py sac HalfCheetah-v5 --steps 100000 --seed 100 --eval-every 5000 --out <dir>

SB3's checkpoints are pickles: resume only from files this script wrote on this machine.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

ZOO = {  # algo -> RL Zoo's MuJoCo kwargs (its hyperparams/<algo>.yml `mujoco-defaults`; PPO: Hopper's entry)
    "sac": dict(learning_starts=10_000),
    "td3": dict(learning_starts=10_000),
    "ppo": dict(n_steps=512, batch_size=32, gamma=0.999, learning_rate=9.80828e-05, ent_coef=0.00229519,
                clip_range=0.2, n_epochs=5, gae_lambda=0.99, max_grad_norm=0.7, vf_coef=0.835671),
}
# PPO's policy_kwargs: log_std_init -2, ortho_init false, ReLU, 256-256 for pi and vf (built in main: nn.ReLU)
NORMALIZE = {"ppo"}  # Zoo's `normalize: true`: VecNormalize with the algorithm's gamma
NOISE_STD = {"td3": 0.1}  # Zoo's `noise_type: normal, noise_std: 0.1`: SB3 adds it to actions scaled to [-1, 1]


def evaluate(model, env_id: str, seed: int, episodes: int, env_kwargs: dict | None = None,
             normalize=None, first_seed: int | None = None) -> list[float]:
    """Greedy returns of `episodes` episodes, episode i seeded seed + 2 + i (also sb3_reference.py's), or
    first_seed + i where given (the final evaluation's fresh seeds, as `evaluate.py seed=` seeds ours).
    `normalize`: the training VecNormalize, whose observation statistics the policy reads through
    (frozen: normalize_obs does not update them), on the true reward."""
    returns = []
    for i in range(episodes):
        env = gym.make(env_id, **(env_kwargs or {}))
        obs, _ = env.reset(seed=(seed + 2 if first_seed is None else first_seed) + i)
        done, total = False, 0.0
        while not done:
            action, _ = model.predict(obs if normalize is None else normalize.normalize_obs(obs), deterministic=True)
            obs, reward, terminated, truncated, _ = env.step(action)
            total, done = total + float(reward), terminated or truncated
        returns.append(total)
        env.close()
    return returns


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("algo", choices=sorted(ZOO))
    parser.add_argument("env_id")
    parser.add_argument("--steps", type=int, default=1_000_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--eval-every", type=int, default=20_000)
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument("--checkpoint-every", type=int, default=100_000)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--resume", action="store_true")
    parser.add_argument("--final-episodes", type=int, default=100,
                        help="greedy episodes of the last weights at the end, written to <out>/final.json")
    parser.add_argument("--final-seed", type=int, default=10_000, help="the final episode i is seeded final-seed + i")
    args = parser.parse_args()
    if args.env_id not in gym.registry:
        parser.error(f"unknown env {args.env_id!r}: this script runs Gymnasium ids such as HalfCheetah-v5, Hopper-v5")
    torch.set_num_threads(1)
    import stable_baselines3
    from stable_baselines3 import PPO, SAC, TD3
    from stable_baselines3.common.noise import NormalActionNoise
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    algo_class = {"sac": SAC, "td3": TD3, "ppo": PPO}[args.algo]
    args.out.mkdir(parents=True, exist_ok=True)
    env = gym.make(args.env_id)
    if args.algo in NORMALIZE:
        env = VecNormalize(DummyVecEnv([lambda: gym.make(args.env_id)]), gamma=ZOO[args.algo]["gamma"])
        if args.resume and (args.out / "vecnormalize.pkl").is_file():
            env = VecNormalize.load(str(args.out / "vecnormalize.pkl"), env.venv)
    ckpt = args.out / "model.zip"
    if args.resume and ckpt.is_file():
        model = algo_class.load(ckpt, env=env, device="cpu")
        if args.algo != "ppo":
            model.load_replay_buffer(args.out / "replay_buffer.pkl")
        done = model.num_timesteps
        progress = json.loads((args.out / "progress.json").read_text())
        wall, cpu = progress["wall_s"], progress.get("cpu_s", 0.0)
    else:
        kwargs = dict(ZOO[args.algo])
        if args.algo in NOISE_STD:
            n = env.action_space.shape[-1]
            kwargs["action_noise"] = NormalActionNoise(np.zeros(n), NOISE_STD[args.algo] * np.ones(n))
        if args.algo == "ppo":
            kwargs["policy_kwargs"] = dict(log_std_init=-2, ortho_init=False, activation_fn=torch.nn.ReLU,
                                           net_arch=dict(pi=[256, 256], vf=[256, 256]))
        model = algo_class("MlpPolicy", env, seed=args.seed, device="cpu", verbose=0, **kwargs)
        done, wall, cpu = 0, 0.0, 0.0
        (args.out / "run.json").write_text(json.dumps({
            "algo": args.algo, "env": args.env_id, "seed": args.seed, "kwargs": ZOO[args.algo],
            "vecnormalize": args.algo in NORMALIZE,
            "noise_std": NOISE_STD.get(args.algo), "steps": args.steps,
            "stable_baselines3": stable_baselines3.__version__, "torch": torch.__version__,
            "gymnasium": gym.__version__, "python": platform.python_version()}, indent=2))
    while done < args.steps:
        chunk = min(args.eval_every - done % args.eval_every, args.steps - done)
        start, start_cpu = time.perf_counter(), time.process_time()
        model.learn(chunk, reset_num_timesteps=False)
        wall, cpu = wall + time.perf_counter() - start, cpu + time.process_time() - start_cpu
        done = model.num_timesteps
        returns = evaluate(model, args.env_id, args.seed, args.eval_episodes,
                           normalize=env if args.algo in NORMALIZE else None)
        with open(args.out / "curve.jsonl", "a") as f:
            f.write(json.dumps({"steps": done, "mean": float(np.mean(returns)), "std": float(np.std(returns)),
                                "returns": returns, "train_wall_s": round(wall, 1),
                                "train_cpu_s": round(cpu, 1)}) + "\n")
        print(f"{done:,} steps: {np.mean(returns):.1f} +- {np.std(returns):.1f} ({wall / 60:.1f} min training)",
              flush=True)
        if done % args.checkpoint_every == 0 or done >= args.steps:
            model.save(ckpt)
            if args.algo == "ppo":
                env.save(str(args.out / "vecnormalize.pkl"))
            else:
                model.save_replay_buffer(args.out / "replay_buffer.pkl")
            (args.out / "progress.json").write_text(json.dumps({"steps": done, "wall_s": wall, "cpu_s": cpu}))
    if args.final_episodes and not (args.out / "final.json").is_file():
        returns = evaluate(model, args.env_id, args.seed, args.final_episodes, first_seed=args.final_seed,
                           normalize=env if args.algo in NORMALIZE else None)
        (args.out / "final.json").write_text(json.dumps({
            "steps": done, "weights": "last",
            "episode_seeds": [args.final_seed, args.final_seed + args.final_episodes - 1],
            "mean": float(np.mean(returns)), "std": float(np.std(returns)), "p5": float(np.percentile(returns, 5)),
            "min": float(np.min(returns)), "returns": returns, "train_wall_s": round(wall, 1),
            "train_cpu_s": round(cpu, 1)}, indent=2))
        print(f"final, {args.final_episodes} episodes from seed {args.final_seed}: "
              f"{np.mean(returns):.1f} +- {np.std(returns):.1f}", flush=True)


if __name__ == "__main__":
    main()

"""The generic trainer: collector -> (replay buffer) -> loss -> optimizer -> target update ->
schedules -> evaluation / logging / checkpoints. It knows no algorithm by name; an algorithm module
(`cfg.algo.builder`) builds the `Agent` it drives."""

from __future__ import annotations

import random
import time
from functools import partial
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import torch
from hydra.utils import get_method, instantiate
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from rlpipe.agent import Agent, TrainingDiverged
from rlpipe.config import check_config
from rlpipe.envs import make_env
from rlpipe.evaluation import episode_returns, random_policy
from rlpipe.run_outputs import MetricsLog, plot_curve, save_checkpoint, versions, write_json
from rlpipe.video import record_episodes


def make_update(agent: Agent, compile: bool):
    """One gradient step on a batch; the sum of the loss module's `loss*` terms is minimised."""
    params = list(agent.loss.parameters())

    def update(batch):
        losses = agent.loss(batch)
        loss = sum(v for k, v in losses.items() if k.startswith("loss"))
        agent.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        if agent.max_grad_norm is not None:
            torch.nn.utils.clip_grad_norm_(params, agent.max_grad_norm)
        agent.optimizer.step()
        return loss.detach()

    # Per-call Python overhead in the loss dominates at these network sizes; compiling the whole
    # step roughly halves it here (FACTS.md, benchmarks/throughput.py).
    return torch.compile(update) if compile else update


def last_checkpoint(ckpt_dir: Path) -> Path | None:
    found = sorted(ckpt_dir.glob("iter_*.pt"))
    return found[-1] if found else None


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


def train(cfg: DictConfig, run_dir: Path) -> dict:
    check_config(cfg)
    run_dir.mkdir(parents=True, exist_ok=True)
    t = SimpleNamespace(**OmegaConf.to_container(cfg.trainer))  # plain attributes: read every iteration
    torch.set_num_threads(t.torch_threads)
    seed_everything(cfg.seed)
    (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))

    spec_env = make_env(cfg.env, train=True, seed=cfg.seed)  # what the agent's networks are shaped by
    eval_env = make_env(cfg.env, train=False, seed=cfg.seed + 1, num_envs=t.eval_episodes)
    make_agent = get_method(cfg.algo.builder)
    agent: Agent = make_agent(cfg.algo, spec_env, total_updates=t.iterations * cfg.algo.updates_per_batch)
    spec_env.close()
    if agent.env_transforms is not None:  # built before the agent: building it later shifts the seeds' streams
        for transform in agent.env_transforms():
            eval_env.append_transform(transform)
    # A factory, not an env: worker processes build their own.
    env_factory = partial(make_env, cfg.env, train=True, seed=cfg.seed, policy_transforms=agent.env_transforms)
    num_workers = cfg.collector.get("num_workers", 1)
    frames_per_batch = agent.frames_per_batch * num_workers
    collector = instantiate(
        cfg.collector, create_env_fn=env_factory, policy=agent.collect_policy, frames_per_batch=frames_per_batch,
        total_frames=agent.init_random_frames + t.iterations * frames_per_batch,
        init_random_frames=agent.init_random_frames, postproc=agent.postproc,
    )
    if num_workers > 1:  # every worker was built with cfg.seed: give each its own, consecutive seeds
        collector.set_seed(cfg.seed)
    update = make_update(agent, t.compile and agent.compilable)
    logger = instantiate(cfg.logger.backend, log_dir=str(run_dir)) if cfg.logger.backend else None
    metrics = MetricsLog(run_dir / "metrics.csv", logger)
    ckpt_dir = run_dir / "checkpoints"

    best = {"eval_return_mean": -float("inf"), "iteration": None, "policy": None}

    def evaluate(iteration: int) -> tuple[float, float]:
        returns = episode_returns(eval_env, agent.policy, cfg.env.max_episode_steps)
        mean = returns.mean().item()
        if mean > best["eval_return_mean"]:  # keep the best evaluated policy (small: a state dict copy)
            best.update(eval_return_mean=mean, iteration=iteration,
                        policy={k: v.detach().clone() for k, v in agent.policy.state_dict().items()})
        return mean, returns.std().item()

    def checkpoint(iteration: int, frames: int) -> None:
        state = {"agent": agent.state_dict(), "iteration": iteration, "frames": frames,
                 "algo": cfg.algo.name, "env": cfg.env.name, "config": OmegaConf.to_container(cfg, resolve=True)}
        save_checkpoint(ckpt_dir / f"iter_{iteration:08d}.pt", state)
        for old in sorted(ckpt_dir.glob("iter_*.pt"))[: -t.keep_checkpoints]:
            old.unlink()

    random_return = episode_returns(eval_env, random_policy(eval_env), cfg.env.max_episode_steps).mean().item()
    eval_mean, eval_std = evaluate(0)
    start = last_time = time.perf_counter()
    metrics.log({"iteration": 0, "frames": 0, "eval_return_mean": eval_mean, "eval_return_std": eval_std,
                 "wall_time_s": 0.0, **agent.metrics()})

    iteration = frames = last_iteration = 0
    loss = torch.tensor(float("nan"))
    bar = tqdm(total=t.iterations, disable=not t.progress_bar, mininterval=1.0, dynamic_ncols=True)
    for batch in collector:
        frames += batch.numel()
        if agent.replay_buffer is not None:
            agent.replay_buffer.extend(batch.reshape(-1))
        if frames <= agent.init_random_frames:  # warm-up: the random policy fills the buffer
            continue
        iteration += 1
        for _ in range(agent.updates_per_batch):
            loss = update(agent.replay_buffer.sample() if agent.replay_buffer is not None else batch)
            if not torch.isfinite(loss):  # stop before a poisoned step reaches a checkpoint
                raise TrainingDiverged(f"iteration {iteration}: the loss is {loss.item()}; the last good checkpoint "
                                       f"is {last_checkpoint(ckpt_dir)}")
            if agent.target_updater is not None:
                agent.target_updater.step()
            for schedule in agent.schedules:
                schedule.step()

        evaluated = iteration % t.eval_every == 0
        if evaluated:
            eval_mean, eval_std = evaluate(iteration)
        if evaluated or iteration % t.log_every == 0:
            bad = [name for name, p in agent.loss.named_parameters() if not torch.isfinite(p).all()]
            if bad:
                raise TrainingDiverged(f"iteration {iteration}: non-finite values in {bad[0]}; the last good "
                                       f"checkpoint is {last_checkpoint(ckpt_dir)}")
            now = time.perf_counter()
            rate = (iteration - last_iteration) / (now - last_time)
            last_iteration, last_time = iteration, now
            extra = agent.metrics()
            metrics.log({"iteration": iteration, "frames": frames, "loss": loss.item(),
                         "eval_return_mean": eval_mean if evaluated else None,
                         "eval_return_std": eval_std if evaluated else None,
                         "wall_time_s": now - start, "iterations_per_s": rate, **extra})
            bar.update(iteration - bar.n)
            bar.set_postfix(eval_return=f"{eval_mean:.1f}", **{k: f"{v:.3f}" for k, v in extra.items()})
        if t.video_every and iteration % t.video_every == 0:  # only this env renders: rendering slows stepping
            record_episodes(cfg.env, agent.policy, run_dir / "videos" / f"iter_{iteration:08d}", episodes=1,
                            seed=cfg.seed + 3, policy_transforms=agent.env_transforms)
        if iteration % t.checkpoint_every == 0 and iteration < t.iterations:
            checkpoint(iteration, frames)
    bar.close()
    train_time = time.perf_counter() - start
    collector.shutdown()
    checkpoint(iteration, frames)
    metrics.close()

    # Final evaluation of the last weights and of the best evaluated ones, on the same fresh episodes.
    def final_returns() -> dict[str, float]:
        env = make_env(cfg.env, train=False, seed=cfg.seed + 2, num_envs=t.final_eval_episodes,
                       policy_transforms=agent.env_transforms)
        r = episode_returns(env, agent.policy, cfg.env.max_episode_steps)
        return {"mean": r.mean().item(), "std": r.std().item(), "min": r.min().item(), "max": r.max().item()}

    last = final_returns()
    save_checkpoint(run_dir / "best_policy.pt", {"policy": best["policy"], "iteration": best["iteration"],
                                                  "algo": cfg.algo.name, "env": cfg.env.name})
    agent.policy.load_state_dict(best["policy"])
    best_eval = final_returns()
    final = best_eval if t.final_policy == "best_eval" else last
    summary = {
        "algo": cfg.algo.name, "env": cfg.env.name, "seed": cfg.seed, "iterations": iteration, "frames": frames,
        "final_eval_episodes": t.final_eval_episodes, "final_policy": t.final_policy,
        **{f"final_return_{k}": v for k, v in final.items()},
        "last_policy_return": last, "best_eval_policy_return": best_eval,
        "best_eval_iteration": best["iteration"], "best_eval_return_mean": best["eval_return_mean"],
        "random_policy_return": random_return, "last_eval_return_mean": eval_mean,
        "wall_time_s": train_time, "iterations_per_s": iteration / train_time, "versions": versions(),
    }
    write_json(run_dir / "summary.json", summary)
    plot_curve(run_dir / "metrics.csv", run_dir / "training_curve.png", title=f"Training Progress ({cfg.env.name})",
               ylim=cfg.env.get("plot_ylim"), baseline=random_return)
    if logger is not None:
        logger.experiment.flush()
    return summary

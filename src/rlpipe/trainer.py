"""The generic trainer: collector -> (replay buffer) -> loss -> optimizer -> target update ->
schedules -> evaluation / logging / checkpoints. It knows no algorithm by name; an algorithm module
(`cfg.algo.builder`) builds the `Agent` it drives."""

from __future__ import annotations

import random
import signal
import sys
import time
from functools import partial
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import torch
from hydra.utils import get_method, instantiate
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from rlpipe import env_state
from rlpipe.agent import Agent, CollectorFailed, ConfigError, TrainingDiverged, TrainingInterrupted
from rlpipe.config import check_config
from rlpipe.envs import make_env
from rlpipe.evaluation import episode_returns, random_policy
from rlpipe.run_outputs import (
    MetricsLog,
    atomic_write,
    last_checkpoint,
    load_checkpoint,
    plot_curve,
    save_checkpoint,
    versions,
    write_json,
)
from rlpipe.video import record_episodes


def make_update(agent: Agent, compile: bool):
    """One gradient step on a batch; the sum of the loss module's `loss*` terms is minimised."""
    params = list(agent.loss.parameters())

    def total_loss(batch):
        losses = agent.loss(batch)
        return sum(v for k, v in losses.items() if k.startswith("loss"))

    # Per-call Python overhead in the loss dominates at these network sizes, so the loss (its forward,
    # and through AOTAutograd its backward) is compiled. Only the loss: Dynamo will not trace
    # `Optimizer.zero_grad`, and compiling the whole step split it into three graphs (measured for
    # the DQN defaults: 1.01 ms per step whole, 0.75 ms loss-only with the algorithms' fused Adam).
    forward = torch.compile(total_loss) if compile else total_loss

    def update(batch):
        loss = forward(batch)
        agent.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        if agent.max_grad_norm is not None:
            torch.nn.utils.clip_grad_norm_(params, agent.max_grad_norm)
        agent.optimizer.step()
        return loss.detach()

    return update


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


def rng_state() -> dict:
    """torch, numpy and Python RNG states as tensors and plain values (loadable with weights_only)."""
    _, key, pos, has_gauss, cached = np.random.get_state()
    return {"torch": torch.get_rng_state(), "python": random.getstate(),
            "numpy": {"key": torch.from_numpy(key.astype(np.int64)), "pos": pos, "has_gauss": has_gauss,
                      "cached": cached}}


def set_rng_state(state: dict) -> None:
    torch.set_rng_state(state["torch"])
    random.setstate(state["python"])
    n = state["numpy"]
    np.random.set_state(("MT19937", n["key"].numpy().astype(np.uint32), n["pos"], n["has_gauss"], n["cached"]))


class StopRequest:
    """SIGINT / SIGTERM handler for the training loop: the signal only sets a flag, and the loop
    saves a checkpoint and stops at the end of the iteration in progress (never mid-update)."""

    def __init__(self):
        self.signal: str | None = None

    def __enter__(self):
        self._previous = {s: signal.signal(s, self._handle) for s in (signal.SIGINT, signal.SIGTERM)}
        return self

    def _handle(self, signum, frame):
        if self.signal is not None:  # a second Ctrl-C: stop now, the last checkpoint stays intact
            raise KeyboardInterrupt
        self.signal = signal.Signals(signum).name
        print(f"\n{self.signal}: saving a checkpoint at the end of this iteration...", file=sys.stderr, flush=True)

    def __exit__(self, *exc):
        for s, handler in self._previous.items():
            signal.signal(s, handler)


def collector_batches(collector, where):
    """The collector's batches; a collector that fails (a worker process or Ray actor that died)
    becomes one `CollectorFailed` naming the iteration and the last good checkpoint."""
    batches = iter(collector)
    while True:
        try:
            batch = next(batches)
        except StopIteration:
            return
        except Exception as err:
            iteration, checkpoint = where()
            reason = str(err).strip().splitlines()[0] if str(err).strip() else ""
            raise CollectorFailed(f"the collector failed after iteration {iteration} ({type(err).__name__}: "
                                  f"{reason}); the last good checkpoint is {checkpoint}") from err
        yield batch


def train(cfg: DictConfig, run_dir: Path, resume: bool = False) -> dict:
    """Trains `cfg` in `run_dir`; `resume=True` continues the run there from its latest checkpoint."""
    check_config(cfg)
    ckpt_dir = run_dir / "checkpoints"
    resumed = None
    if resume:
        latest = last_checkpoint(ckpt_dir)
        if latest is None:
            raise ConfigError(f"resume={run_dir}: there is no checkpoint to resume from in {ckpt_dir}")
        resumed = load_checkpoint(latest)
        print(f"resuming {run_dir} from {latest.name} (iteration {resumed['iteration']})", file=sys.stderr)
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        if not resume:
            atomic_write(run_dir / "config.yaml", lambda f: f.write(OmegaConf.to_yaml(cfg, resolve=True)), mode="w")
    except OSError as err:
        raise ConfigError(f"cannot write to the run directory {run_dir}: {err.strerror}") from None
    t = SimpleNamespace(**OmegaConf.to_container(cfg.trainer))  # plain attributes: read every iteration
    torch.set_num_threads(t.torch_threads)
    seed_everything(cfg.seed)

    spec_env = make_env(cfg.env, train=True, seed=cfg.seed)  # what the agent's networks are shaped by
    eval_env = make_env(cfg.env, train=False, seed=cfg.seed + 1, num_envs=t.eval_episodes)
    make_agent = get_method(cfg.algo.builder)
    agent: Agent = make_agent(cfg.algo, spec_env, total_updates=t.iterations * cfg.algo.updates_per_batch)
    spec_env.close()
    if resumed is not None:
        agent.load_state_dict(resumed["agent"])
    done_frames = resumed["frames"] if resumed is not None else 0
    if agent.env_transforms is not None:  # built before the agent: building it later shifts the seeds' streams
        for transform in agent.env_transforms():
            eval_env.append_transform(transform)
    # Factories, not envs: worker processes build their own, each worker's copies with their own seeds.
    num_workers = cfg.collector.get("num_workers", 1)
    env_factories = [partial(make_env, cfg.env, train=True, seed=cfg.seed + w * cfg.env.num_envs,
                             policy_transforms=agent.env_transforms) for w in range(num_workers)]
    frames_per_batch = agent.frames_per_batch * num_workers
    # Whole batches of random frames, as the collectors round them: iterations count exactly.
    warmup_frames = -(-agent.init_random_frames // frames_per_batch) * frames_per_batch
    collector = instantiate(
        cfg.collector, _convert_="all",  # the factories list stays a plain list
        create_env_fn=env_factories[0] if num_workers == 1 else env_factories,
        policy=agent.collect_policy, frames_per_batch=frames_per_batch,
        total_frames=warmup_frames + t.iterations * frames_per_batch - done_frames,
        init_random_frames=max(0, warmup_frames - done_frames), postproc=agent.postproc,
    )
    update = make_update(agent, t.compile and agent.compilable)
    logger = instantiate(cfg.logger.backend, log_dir=str(run_dir)) if cfg.logger.backend else None
    # Resumed: rows logged after the checkpoint are dropped, as those iterations run again.
    metrics = MetricsLog(run_dir / "metrics.csv", logger,
                         keep_until_iteration=resumed["iteration"] if resumed is not None else None)

    best = {"eval_return_mean": -float("inf"), "iteration": None, "policy": None}

    def evaluate(iteration: int) -> tuple[float, float]:
        returns = episode_returns(eval_env, agent.policy, cfg.env.max_episode_steps)
        mean = returns.mean().item()
        if mean > best["eval_return_mean"]:  # keep the best evaluated policy (small: a state dict copy)
            best.update(eval_return_mean=mean, iteration=iteration,
                        policy={k: v.detach().clone() for k, v in agent.policy.state_dict().items()})
        return mean, returns.std().item()

    def checkpoint(iteration: int, frames: int) -> None:
        """Everything a resumed run needs; written atomically, the oldest beyond keep_checkpoints removed."""
        state = {"agent": agent.state_dict(), "iteration": iteration, "frames": frames,
                 "algo": cfg.algo.name, "env": cfg.env.name, "config": OmegaConf.to_container(cfg, resolve=True),
                 "rng": rng_state(), "best": best, "last_eval": [eval_mean, eval_std],
                 "random_return": random_return, "wall_time_s": time.perf_counter() - start,
                 "envs": env_state.collector_snapshot(collector, eval_env)}  # None: not restorable exactly
        try:
            save_checkpoint(ckpt_dir / f"iter_{iteration:08d}.pt", state)
        except OSError as err:  # full disk, lost permissions: the previous checkpoints are untouched
            raise OSError(f"could not save the checkpoint at iteration {iteration} in {ckpt_dir} ({err.strerror}); "
                          f"the last good one is {last_checkpoint(ckpt_dir)}") from err
        for old in sorted(ckpt_dir.glob("iter_*.pt"))[: -t.keep_checkpoints]:
            old.unlink()

    if resumed is None:
        random_return = episode_returns(eval_env, random_policy(eval_env), cfg.env.max_episode_steps).mean().item()
        eval_mean, eval_std = evaluate(0)
        start = time.perf_counter()
        metrics.log({"iteration": 0, "frames": 0, "eval_return_mean": eval_mean, "eval_return_std": eval_std,
                     "wall_time_s": 0.0, **agent.metrics()})
        iteration = frames = 0
    else:
        random_return, (eval_mean, eval_std) = resumed["random_return"], resumed["last_eval"]
        best.update(resumed["best"])
        start = time.perf_counter() - resumed["wall_time_s"]
        iteration, frames = resumed["iteration"], resumed["frames"]
        if resumed.get("envs") is not None:  # classic-control envs continue their episodes exactly
            env_state.collector_restore(collector, eval_env, resumed["envs"])
        else:
            print("resume: these envs start new episodes (their simulator state cannot be saved)", file=sys.stderr)
        set_rng_state(resumed["rng"])
    last_time, last_iteration = time.perf_counter(), iteration
    loss = torch.tensor(float("nan"))
    bar = tqdm(total=t.iterations, initial=iteration, disable=not t.progress_bar, mininterval=1.0,
               dynamic_ncols=True)
    with StopRequest() as stop:
        # The lambda reads the iteration at the moment the collector fails, hence the late binding.
        for batch in collector_batches(collector, lambda: (iteration, last_checkpoint(ckpt_dir))):  # noqa: B023
            frames += batch.numel()
            if agent.replay_buffer is not None:
                agent.replay_buffer.extend(batch.reshape(-1))
            if frames <= warmup_frames:  # warm-up: the random policy fills the buffer
                continue
            iteration += 1
            # Off-policy: one replay draw holds every update's minibatch (the buffer does not change
            # between them, and each draw costs ~0.15 ms of replay-buffer overhead), split only when
            # there are several (`chunk(1)` alone costs ~30 us); on-policy: the batch.
            if agent.replay_buffer is None:
                minibatches = [batch] * agent.updates_per_batch
            else:
                draw = agent.replay_buffer.sample()
                minibatches = draw.chunk(agent.updates_per_batch) if agent.updates_per_batch > 1 else (draw,)
            for minibatch in minibatches:
                loss = update(minibatch)
                if not torch.isfinite(loss):  # stop before a poisoned step reaches a checkpoint
                    raise TrainingDiverged(f"iteration {iteration}: the loss is {loss.item()}; the last good "
                                           f"checkpoint is {last_checkpoint(ckpt_dir)}")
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
            if t.video_every and iteration % t.video_every == 0:  # only this env renders (rendering is slow)
                record_episodes(cfg.env, agent.policy, run_dir / "videos" / f"iter_{iteration:08d}", episodes=1,
                                seed=cfg.seed + 3, policy_transforms=agent.env_transforms)
            if iteration % t.checkpoint_every == 0 and iteration < t.iterations:
                checkpoint(iteration, frames)
            if stop.signal is not None:
                break
    bar.close()
    train_time = time.perf_counter() - start
    collector.shutdown()
    checkpoint(iteration, frames)
    metrics.close()
    if stop.signal is not None and iteration < t.iterations:
        raise TrainingInterrupted(f"{stop.signal} at iteration {iteration}: checkpoint saved; resume with\n"
                                  f"  python src/train.py resume={run_dir}")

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

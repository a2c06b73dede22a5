"""The generic trainer: collector -> (replay buffer) -> loss -> optimizer -> target update ->
schedules -> evaluation / logging / checkpoints. It knows no algorithm by name; an algorithm module
(`cfg.algo.builder`) builds the `Agent` it drives.

`num_seeds=K` trains K independent members of one recipe in this process (rlpipe/members.py): the
agent's networks are stacked, the envs hold every member's copies, and each member gets its own
outputs in `seed_<s>/`. One seed (K=1) writes them into the run directory itself, as always.

`train` reads in three phases: `setup` (envs, agent, collector, outputs; or a resumed checkpoint),
`loop` (the training iterations), `finish` (final evaluation of the last and the best weights, and
each member's summary).
"""

from __future__ import annotations

import os
import random
import signal
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import torch
from hydra.utils import get_method, instantiate
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from rlpipe import env_state, observation_stats
from rlpipe.agent import Agent
from rlpipe.config import check_config, compile_options
from rlpipe.envs import make_env
from rlpipe.errors import CollectorFailed, ConfigError, TrainingDiverged, TrainingInterrupted, TrainingStopped
from rlpipe.evaluation import episode_returns, episode_std, random_policy
from rlpipe.members import (
    clip_grad_norm_per_member,
    load_member_state_dict,
    member_loss,
    member_state_dict,
    workers_to_member_major,
)
from rlpipe.run_outputs import (
    RUN_LOG,
    MetricsLog,
    atomic_write,
    last_checkpoint,
    plot_curve,
    save_checkpoint,
    versions,
    write_json,
)
from rlpipe.video import record_episodes


def make_update(agent: Agent, compile: bool, compile_options: dict | None = None):
    """One gradient step on a batch. Each member minimises the sum of the loss module's `loss*`
    terms, each reduced to that member's mean; the step returns the members' losses ([K]).
    `compile_options`: inductor options for the compiled loss (rlpipe.config.compile_options)."""
    named = list(agent.loss.named_parameters())
    params, dims = [p for _, p in named], [agent.member_dim(name) for name, _ in named]
    members = agent.members

    def member_losses(batch):
        losses = agent.loss(batch)
        return sum(member_loss(v, members) for k, v in losses.items() if k.startswith("loss"))

    # Per-call Python overhead in the loss dominates at these network sizes, so the loss (its forward,
    # and through AOTAutograd its backward) is compiled. Only the loss: Dynamo will not trace
    # `Optimizer.zero_grad`, and compiling the whole step split it into three graphs (measured for
    # the DQN defaults: 1.01 ms per step whole, 0.75 ms loss-only with the algorithms' fused Adam).
    if compile:
        settle_lazy_attributes(agent.loss)
    forward = torch.compile(member_losses, options=compile_options or None) if compile else member_losses

    def update(batch):
        loss = forward(batch)
        agent.optimizer.zero_grad(set_to_none=True)
        loss.sum().backward()  # members share no parameter: each gets exactly its own gradient
        if agent.max_grad_norm is not None:
            clip_grad_norm_per_member(params, agent.max_grad_norm, members, dims)
        agent.optimizer.step()
        return loss.detach()

    return update


def settle_lazy_attributes(loss: torch.nn.Module) -> None:
    """TorchRL's losses and value estimators fill some attributes on their first call (DQNLoss's
    `in_keys`, GAE's `vmap_randomness`). Compiled, that first call is traced with them unset and
    the second call recompiles (measured: the recompile took 2.5 s for DQN; one more graph for A2C's
    GAE). Reading them once first, eagerly, leaves nothing for the first call to fill."""
    for module in loss.modules():
        for name in ("in_keys", "vmap_randomness"):
            if isinstance(getattr(type(module), name, None), property):
                try:
                    getattr(module, name)
                except AttributeError:  # DistributionalDQNLoss has the property but never sets in_keys
                    pass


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
        # Only the main thread may set handlers; a run in another thread (a Ray Tune trial) leaves
        # signals to its host.
        main = threading.current_thread() is threading.main_thread()
        self._previous = {s: signal.signal(s, self._handle) for s in (signal.SIGINT, signal.SIGTERM)} if main else {}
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


@dataclass
class Member:
    """One member's outputs and bookkeeping: its seed, directory, metrics and best evaluation."""

    seed: int
    dir: Path
    metrics: MetricsLog | None = None
    logger: Any = None
    # The best evaluations' weights, best first: trainer.validation_candidates of them for
    # `final_policy=validated`, else the best alone. Each {"eval_return_mean", "iteration", "policy"}.
    candidates: list[dict] = field(default_factory=list)

    @property
    def best(self) -> dict:
        return self.candidates[0] if self.candidates else {"eval_return_mean": -float("inf"), "iteration": None,
                                                           "policy": None}


@dataclass
class Run:
    """What the three phases share."""

    cfg: DictConfig
    t: SimpleNamespace  # trainer settings as plain attributes: read every iteration
    dir: Path
    agent: Agent
    collector: Any
    eval_env: Any
    members: list[Member]
    update: Any
    warmup_frames: int
    iteration: int = 0
    frames: int = 0  # all members' frames
    eval_mean: torch.Tensor | None = None  # [K], the last periodic evaluation
    eval_std: torch.Tensor | None = None
    random_return: list[float] | None = None
    start: float = 0.0
    stopped_by: str | None = None  # a signal's name, or "on_evaluate"
    # Called after every periodic evaluation with (iteration, each member's mean return); a true
    # result stops the run there (a search's pruner, rlpipe/search.py).
    on_evaluate: Callable[[int, list[float]], bool] | None = None
    _solo: Any = None

    @property
    def ckpt_dir(self) -> Path:
        return self.dir / "checkpoints"

    @property
    def seeds(self) -> list[int]:
        return [m.seed for m in self.members]

    def evaluate(self) -> None:
        """The periodic greedy evaluation of every member; keeps each member's best weights (its candidates)."""
        returns = episode_returns(self.eval_env, self.agent.policy, self.cfg.env.max_episode_steps)
        returns = returns.reshape(len(self.members), -1)
        self.eval_mean, self.eval_std = returns.mean(1), episode_std(returns, 1)
        RUN_LOG.info(f"iteration {self.iteration}: eval return " + ", ".join(
            f"{m:.1f}" for m in self.eval_mean.tolist()) + (f" (seeds {self.seeds})" if len(self.members) > 1 else ""))
        keep = self.t.validation_candidates if self.t.final_policy == "validated" else 1
        for k, member in enumerate(self.members):
            mean = self.eval_mean[k].item()
            if len(member.candidates) < keep or mean > member.candidates[-1]["eval_return_mean"]:
                member.candidates.append({"eval_return_mean": mean, "iteration": self.iteration,  # small copies
                                          "policy": member_state_dict(self.agent.policy, k),
                                          "networks": self.agent.member_networks(k)})
                # stable: of equal evaluations the earlier stays ahead (the first maximum is the best)
                member.candidates = sorted(member.candidates, key=lambda c: -c["eval_return_mean"])[:keep]
        if self.on_evaluate is not None and self.on_evaluate(self.iteration, self.eval_mean.tolist()):
            self.stopped_by = "on_evaluate"

    def checkpoint(self) -> None:
        """Everything a resumed run needs; written atomically, the oldest beyond keep_checkpoints removed."""
        cfg = self.cfg
        state = {"agent": self.agent.state_dict(), "iteration": self.iteration, "frames": self.frames,
                 "algo": cfg.algo.name, "env": cfg.env.name, "config": OmegaConf.to_container(cfg, resolve=True),
                 "member_seeds": self.seeds, "rng": rng_state(), "candidates": [m.candidates for m in self.members],
                 "last_eval": [self.eval_mean.tolist(), self.eval_std.tolist()],
                 "random_return": self.random_return, "wall_time_s": time.perf_counter() - self.start,
                 "envs": env_state.collector_snapshot(self.collector, self.eval_env)}  # None: not restorable
        try:
            save_checkpoint(self.ckpt_dir / f"iter_{self.iteration:08d}.pt", state)
        # Full disk, lost permissions: the previous checkpoints are untouched. torch's zip writer
        # reports a full disk as a RuntimeError ("unexpected pos"), not an OSError.
        except (OSError, RuntimeError) as err:
            reason = getattr(err, "strerror", None) or str(err).strip().splitlines()[0]
            if isinstance(err, RuntimeError):
                reason = f"{reason}: the disk is probably full"
            last = last_checkpoint(self.ckpt_dir)
            raise OSError(f"could not save the checkpoint at iteration {self.iteration} in {self.ckpt_dir} "
                          f"({reason}); " + (f"the last good one is {last}" if last is not None else
                                             "no checkpoint has been saved yet")) from err
        for old in sorted(self.ckpt_dir.glob("iter_*.pt"))[: -self.t.keep_checkpoints]:
            old.unlink()

    def solo_policy(self, k: int):
        """Member k's current policy as the one-seed network (videos: an env of one copy)."""
        if len(self.members) == 1:
            return self.agent.policy
        if self._solo is None:
            env = make_env(self.cfg.env, train=True, seed=self.members[0].seed)
            self._solo = get_method(self.cfg.algo.builder)(self.cfg.algo, env, iterations=1,
                                                           device=self.cfg.get("device", "cpu")).policy
            env.close()
        self._solo.load_state_dict(member_state_dict(self.agent.policy, k))
        return self._solo


def train(cfg: DictConfig, run_dir: Path, resume: bool = False, member_seeds: list[int] | None = None,
          on_evaluate: Callable[[int, list[float]], bool] | None = None) -> dict:
    """Trains `cfg` in `run_dir`; `resume=True` continues the run there from its latest checkpoint.
    The members' seeds are `cfg.seed .. cfg.seed + cfg.num_seeds - 1` unless `member_seeds` lists
    them; the run's own random stream (exploration, replay draws, sampled actions) is seeded by
    `cfg.seed`, and member k takes its own part of every draw. `on_evaluate(iteration, members'
    mean returns)` follows every periodic evaluation; returning true stops the run (`TrainingStopped`)."""
    run = setup(cfg, run_dir, resume, member_seeds, on_evaluate)
    loop(run)  # stopped at the first evaluation already: one iteration, and the loop's clean exit
    if run.stopped_by == "on_evaluate":
        raise TrainingStopped(f"stopped by on_evaluate at iteration {run.iteration} ({run.frames} frames)", run.frames)
    if run.stopped_by is not None and run.iteration < run.t.iterations:
        raise TrainingInterrupted(f"{run.stopped_by} at iteration {run.iteration}: checkpoint saved; resume with\n"
                                  f"  python src/train.py resume={run_dir}", int(signal.Signals[run.stopped_by]))
    return finish(run)


def setup(cfg: DictConfig, run_dir: Path, resume: bool, member_seeds: list[int] | None,
          on_evaluate: Callable[[int, list[float]], bool] | None = None) -> Run:
    check_config(cfg)
    ckpt_dir = run_dir / "checkpoints"
    resumed = None
    if resume:
        latest, resumed = newest_readable_checkpoint(ckpt_dir, run_dir)
        member_seeds = resumed["member_seeds"]
        print(f"resuming {run_dir} from {latest.name} (iteration {resumed['iteration']})", file=sys.stderr)
    seeds = list(member_seeds) if member_seeds is not None else [cfg.seed + k for k in range(cfg.num_seeds)]
    if len(set(seeds)) != len(seeds):
        raise ConfigError(f"the members' seeds must differ: {seeds}")
    several = len(seeds) > 1
    members = [Member(s, run_dir / f"seed_{s}" if several else run_dir) for s in seeds]
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        if not resume:
            claim(run_dir)
            write_config(run_dir, cfg)
            for m in members if several else []:  # each member's config: a one-seed run of the recipe
                write_config(m.dir, OmegaConf.merge(cfg, {"seed": m.seed, "num_seeds": 1}))
    except OSError as err:
        raise ConfigError(f"cannot write to the run directory {run_dir}: {err.strerror}") from None
    t = SimpleNamespace(**OmegaConf.to_container(cfg.trainer))
    torch.set_num_threads(t.torch_threads)
    seed_everything(cfg.seed)

    device = cfg.get("device", "cpu")
    spec_env = make_env(cfg.env, train=True, seed=seeds[0])  # one member's env: what the networks are shaped by
    eval_env = make_env(cfg.env, train=False, seed=[s + 1 for s in seeds], num_envs=t.eval_episodes, device=device)
    make_agent = get_method(cfg.algo.builder)
    agent: Agent = make_agent(cfg.algo, spec_env, iterations=t.iterations,
                              seeds=seeds if several else None, device=device)
    spec_env.close()
    stats = None  # the observation statistics this run normalises by: resumed, transferred or measured
    if resumed is not None:
        agent.load_state_dict(resumed["agent"])
        stats = resumed["agent"].get("observation_stats")
    elif cfg.get("init_from") is not None:
        stats = start_from(agent, cfg.init_from, cfg.algo.name, cfg.get("init_from_parts", "all"))
    if stats is None and cfg.env.get("observation_stats_steps", 0) > 0:
        stats = observation_stats.measure(cfg.env, seeds, cfg.env.observation_stats_steps)
    if stats is not None:  # a transferred policy keeps the normalisation it was trained with
        observation_stats.attach(agent, stats)
    done_frames = resumed["frames"] if resumed is not None else 0
    if agent.env_transforms is not None:  # built before the agent: building it later shifts the seeds' streams
        for transform in agent.env_transforms():
            eval_env.append_transform(transform)
    # Factories, not envs: worker processes build their own, each worker's copies with their own seeds.
    num_workers = cfg.collector.get("num_workers", 1)
    env_factories = [partial(make_env, cfg.env, train=True, seed=[s + w * cfg.env.num_envs for s in seeds],
                             policy_transforms=agent.env_transforms, device=device) for w in range(num_workers)]
    frames_per_batch = agent.frames_per_batch * num_workers
    postproc = agent.postproc
    if several and num_workers > 1:  # every worker steps every member's copies: regroup them by member
        postproc = partial(workers_to_member_major, members=len(seeds), then=agent.postproc)
    # Whole batches of random frames, as the collectors round them: iterations count exactly.
    warmup_frames = -(-agent.init_random_frames // frames_per_batch) * frames_per_batch
    collector = instantiate(
        cfg.collector, _convert_="all",  # the factories list stays a plain list
        create_env_fn=env_factories[0] if num_workers == 1 else env_factories,
        policy=agent.collect_policy, frames_per_batch=frames_per_batch,
        total_frames=warmup_frames + t.iterations * frames_per_batch - done_frames,
        init_random_frames=max(0, warmup_frames - done_frames), postproc=postproc,
    )
    update = make_update(agent, t.compile and agent.compilable, compile_options(t.compile_options))
    run = Run(cfg, t, run_dir, agent, collector, eval_env, members, update, warmup_frames, on_evaluate=on_evaluate)
    RUN_LOG.info(f"{'resuming' if resume else 'training'} algo={cfg.algo.name} on {cfg.env.name} "
                 f"({cfg.env.get('backend', 'gymnasium')} backend), seeds {seeds}, {t.iterations} iterations of "
                 f"{frames_per_batch // len(seeds)} frames per member, device {device}, in {run_dir}")
    # Resumed: rows logged after the checkpoint are dropped, as those iterations run again.
    for m in members:
        m.logger = instantiate(cfg.logger.backend, log_dir=str(m.dir)) if cfg.logger.backend else None
        m.metrics = MetricsLog(m.dir / "metrics.csv", m.logger, extra_columns=list(agent.metrics()),
                               keep_until_iteration=resumed["iteration"] if resumed is not None else None)

    if resumed is None:
        random_returns = episode_returns(eval_env, random_policy(eval_env), cfg.env.max_episode_steps)
        run.random_return = random_returns.reshape(len(seeds), -1).mean(1).tolist()
        run.evaluate()
        run.start = time.perf_counter()
        log_row(run, loss=None, evaluated=True, wall_time=0.0, rate=None)
    else:
        run.random_return = resumed["random_return"]
        run.eval_mean, run.eval_std = (torch.tensor(x) for x in resumed["last_eval"])
        # Checkpoints written before the candidates list held each member's best alone ("best").
        n = len(members)
        for m, candidates, best in zip(members, resumed.get("candidates", [[]] * n), resumed.get("best", [None] * n),
                                       strict=True):
            m.candidates = candidates or ([best] if best is not None and best["policy"] is not None else [])
        run.start = time.perf_counter() - resumed["wall_time_s"]
        run.iteration, run.frames = resumed["iteration"], resumed["frames"]
        if resumed.get("envs") is not None:  # classic-control envs continue their episodes exactly
            env_state.collector_restore(collector, eval_env, resumed["envs"])
        else:
            print("resume: these envs start new episodes (their simulator state cannot be saved)", file=sys.stderr)
        set_rng_state(resumed["rng"])
    return run


def start_from(agent: Agent, source: str, algo: str, parts: str = "all") -> dict | None:
    """`init_from=`: every member starts from a trained agent's weights: with `parts=all` every network
    it was trained with (the policy and its critic or Q-networks: an actor fine-tuned against a fresh
    critic is pulled off course before the critic has learned, README "Transfer"), with `parts=policy`
    the policy alone. The rest (optimizer, exploration, replay) starts fresh as the config says, and
    target networks copy the loaded weights. A network of another shape is refused in one line.
    Returns the observation statistics the policy was trained with (None if it had none)."""
    from rlpipe.errors import AgentLoadError
    from rlpipe.saved_agents import initial_weights

    try:
        state = initial_weights(source, algo)
    except AgentLoadError as err:
        raise ConfigError(f"init_from={source}: {err}") from None
    here = member_state_dict(agent.policy, 0)
    policy = state["policy"]
    if policy.keys() != here.keys():
        raise ConfigError(f"init_from={source}: its policy has other layers than this run's "
                          f"({sorted(policy.keys() ^ here.keys())[:3]} in one only)")
    for key, value in here.items():
        if policy[key].shape != value.shape:
            raise ConfigError(f"init_from={source}: its policy does not fit this run's network ({key} is "
                              f"{list(policy[key].shape)} there, {list(value.shape)} here)")
    networks = state["networks"] if parts == "all" else None
    if parts == "all" and networks is None:
        print(f"init_from={source}: its file holds the policy alone (saved before critics were): "
              "the other networks start fresh", file=sys.stderr)
    for k in range(agent.members):
        load_member_state_dict(agent.policy, k, policy)
        if networks is not None:
            try:
                agent.load_member_networks(k, networks)
            except ValueError as err:
                raise ConfigError(f"init_from={source}: its networks do not fit this run's: {err} "
                                  "(init_from_parts=policy loads its policy alone)") from None
    if agent.target_updater is not None:  # TorchRL initialised the targets from the random weights
        agent.target_updater.initialized = False
        agent.target_updater.init_()
    if state["observation_stats"] is None:
        return None
    return {key: value.expand(agent.members, -1) for key, value in state["observation_stats"].items()}


def claim(run_dir: Path) -> None:
    """A new run takes its directory for itself, atomically: a directory that holds (or is being
    given) another run is refused, never written into; only `resume=` continues a run."""
    try:
        os.close(os.open(run_dir / ".run", os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644))
    except FileExistsError:
        raise ConfigError(f"{run_dir} already holds a run: a new run never writes into it (continue that one "
                          f"with resume={run_dir}, or give this one another hydra.run.dir)") from None


def newest_readable_checkpoint(ckpt_dir: Path, run_dir: Path) -> tuple[Path, dict]:
    """The newest checkpoint that reads back as one; a corrupt, truncated or crafted newer one is
    named in one line and set aside (renamed `*.unreadable`), and the one before it is tried."""
    from rlpipe.errors import AgentLoadError
    from rlpipe.saved_agents import read_checkpoint

    candidates = sorted(ckpt_dir.glob("iter_*.pt"), reverse=True)
    if not candidates:
        raise ConfigError(f"resume={run_dir}: there is no checkpoint to resume from in {ckpt_dir}")
    for path in candidates:
        try:
            state = read_checkpoint(path)
            if "agent" not in state or "member_seeds" not in state:
                raise AgentLoadError(f"{path} is not a full training checkpoint")
            return path, state
        except AgentLoadError as err:
            path.rename(path.with_name(path.name + ".unreadable"))
            print(f"resume: {err}; set aside as {path.name}.unreadable, trying the checkpoint before it",
                  file=sys.stderr)
    raise ConfigError(f"resume={run_dir}: none of the {len(candidates)} checkpoints in {ckpt_dir} can be read")


def write_config(directory: Path, cfg: DictConfig) -> None:
    atomic_write(directory / "config.yaml", lambda f: f.write(OmegaConf.to_yaml(cfg, resolve=True)), mode="w")


def log_row(run: Run, loss: torch.Tensor | None, evaluated: bool, wall_time: float,
            rate: float | None) -> dict[str, float]:
    """One metrics row per member: its own loss, evaluation and frames, and the algorithm's values
    (`Agent.metrics`: one for all members, or a list with each member's own). Returns the latter's
    members' means, for the progress bar."""
    extra = run.agent.metrics()
    frames = run.frames // len(run.members)
    losses = [None] * len(run.members) if loss is None else loss.tolist()
    means, stds = (run.eval_mean.tolist(), run.eval_std.tolist()) if evaluated else ([None] * len(run.members),) * 2
    for k, (m, member_loss_value, mean, std) in enumerate(zip(run.members, losses, means, stds, strict=True)):
        own = {key: v[k] if isinstance(v, list) else v for key, v in extra.items()}
        m.metrics.log({"iteration": run.iteration, "frames": frames, "loss": member_loss_value,
                       "eval_return_mean": mean, "eval_return_std": std, "wall_time_s": wall_time,
                       "iterations_per_s": rate, **own})
    return {key: sum(v) / len(v) if isinstance(v, list) else v for key, v in extra.items()}


def loop(run: Run) -> None:
    """Collect, store, update, evaluate, log and checkpoint until the iterations are done or a
    signal asks to stop (then a checkpoint is saved at the end of the iteration in progress)."""
    agent, t = run.agent, run.t
    last_time, last_iteration = time.perf_counter(), run.iteration
    loss = None
    bar = tqdm(total=t.iterations, initial=run.iteration, disable=not t.progress_bar, mininterval=1.0,
               dynamic_ncols=True)
    with StopRequest() as stop:
        # The lambda reads the iteration at the moment the collector fails, hence the late binding.
        for batch in collector_batches(run.collector, lambda: (run.iteration, last_checkpoint(run.ckpt_dir))):
            run.frames += batch.numel()
            if agent.replay_buffer is not None:
                agent.replay_buffer.extend(batch)
            if run.frames <= run.warmup_frames:  # warm-up: the random policy fills the buffer
                continue
            run.iteration += 1
            for minibatch in agent.minibatches(batch):  # replay draws, the fresh batch, or PPO's epochs
                loss = run.update(minibatch)
                if not torch.isfinite(loss).all():  # stop before a poisoned step reaches a checkpoint
                    values = loss.item() if agent.members == 1 else loss.tolist()
                    diverged(run, f"the loss is {values}", (~torch.isfinite(loss)).nonzero()[0].item())
                if agent.after_update is not None:  # e.g. new priorities: never from a non-finite step
                    agent.after_update(minibatch)
                if agent.target_updater is not None:
                    agent.target_updater.step()
                for schedule in agent.schedules:
                    schedule.step()

            evaluated = run.iteration % t.eval_every == 0
            if evaluated:
                run.evaluate()
            if evaluated or run.iteration % t.log_every == 0:
                check_parameters(run)
                now = time.perf_counter()
                rate = (run.iteration - last_iteration) / (now - last_time)
                last_iteration, last_time = run.iteration, now
                extra = log_row(run, loss, evaluated, now - run.start, rate)
                bar.update(run.iteration - bar.n)
                bar.set_postfix(progress_fields(run, extra))
            if t.video_every and run.iteration % t.video_every == 0:  # only this env renders (rendering is slow)
                m = run.members[0]
                record_episodes(run.cfg.env, run.solo_policy(0), m.dir / "videos" / f"iter_{run.iteration:08d}",
                                episodes=1, seed=m.seed + 3,
                                policy_transforms=observation_stats.member_transforms(agent, 0))
            if run.iteration % t.checkpoint_every == 0 and run.iteration < t.iterations:
                run.checkpoint()
            if stop.signal is not None:
                run.stopped_by = stop.signal
            if run.stopped_by is not None:
                break
    bar.close()
    run.collector.shutdown()
    run.checkpoint()
    for m in run.members:
        m.metrics.close()


def progress_fields(run: Run, extra: dict[str, float]) -> dict[str, str]:
    fields = {"eval_return": f"{run.eval_mean.mean().item():.1f}"}
    if len(run.members) > 1:  # the members' mean and their worst
        fields["min"] = f"{run.eval_mean.min().item():.1f}"
    return fields | {k: f"{v:.3f}" for k, v in extra.items()}


def diverged(run: Run, what: str, k: int) -> None:
    member = f" (member seed {run.members[k].seed})" if len(run.members) > 1 else ""
    last = last_checkpoint(run.ckpt_dir)
    where = f"the last good checkpoint is {last}" if last is not None else "no checkpoint has been saved yet"
    raise TrainingDiverged(f"iteration {run.iteration}{member}: {what}; {where}")


def check_parameters(run: Run) -> None:
    for name, p in run.agent.loss.named_parameters():  # every parameter is stacked by member
        finite = torch.isfinite(p).movedim(run.agent.member_dim(name), 0).reshape(run.agent.members, -1).all(1)
        if not finite.all():
            diverged(run, f"non-finite values in {name}", (~finite).nonzero()[0].item())


def validate(run: Run, last_policies: list[dict], mean_returns: Callable[[], torch.Tensor],
             load: Callable[[list[dict]], None]) -> list[list[dict]]:
    """`trainer.final_policy=validated`: each member's candidates (its best few periodic evaluations'
    weights, and its last weights), each re-evaluated on the same `validation_episodes` episodes of
    their own (seeds s + 4: neither the periodic evaluations' nor the final test episodes). A
    maximum over ~150 ten-episode evaluations is mostly luck; on 50 fresh episodes the luck is
    small. Returns every member's candidates with their validation mean."""
    options = [[*m.candidates, {"eval_return_mean": run.eval_mean[k].item(), "iteration": run.iteration,
                                "policy": last_policies[k], "networks": run.agent.member_networks(k), "last": True}]
               for k, m in enumerate(run.members)]
    # Candidate j of every member at once; a member with fewer candidates repeats its last.
    for j in range(max(len(o) for o in options)):
        load([o[min(j, len(o) - 1)]["policy"] for o in options])
        means = mean_returns().tolist()
        for k, o in enumerate(options):
            if j < len(o):
                o[j]["validation_return_mean"] = means[k]
    return options


def save_policy(path: Path, candidate: dict, cfg: DictConfig, stats: dict | None) -> None:
    """A member's chosen weights: its policy, every network it was trained with (for `init_from`)
    and the observation statistics its policy reads through (None without)."""
    save_checkpoint(path, {"policy": candidate["policy"], "networks": candidate.get("networks"),
                           "observation_stats": stats, "iteration": candidate["iteration"],
                           "algo": cfg.algo.name, "env": cfg.env.name})


def finish(run: Run) -> dict:
    """Evaluates the last and each member's best weights (and with `final_policy=validated` the
    validated ones) on the same fresh episodes, writes each member's best_policy.pt (and
    validated_policy.pt), summary.json and curve; returns the run's summary (one seed: its own)."""
    cfg, t, agent = run.cfg, run.t, run.agent
    train_time = time.perf_counter() - run.start
    seeds, k_members = run.seeds, len(run.members)

    def returns(seed_offset: int, episodes: int) -> torch.Tensor:  # [K, episodes], the same episodes each call
        env = make_env(cfg.env, train=False, seed=[s + seed_offset for s in seeds], num_envs=episodes,
                       policy_transforms=agent.env_transforms, device=cfg.get("device", "cpu"))
        r = episode_returns(env, agent.policy, cfg.env.max_episode_steps).reshape(k_members, -1)
        env.close()
        return r

    def final_returns() -> list[dict[str, float]]:  # the test episodes (seeds s + 2), never chosen on
        return [{"mean": x.mean().item(), "std": episode_std(x).item(), "min": x.min().item(), "max": x.max().item()}
                for x in returns(2, t.final_eval_episodes)]

    def load(policies: list[dict]) -> None:
        for k, policy in enumerate(policies):
            load_member_state_dict(agent.policy, k, policy)

    last_policies = [member_state_dict(agent.policy, k) for k in range(k_members)]
    last = final_returns()
    for k, m in enumerate(run.members):
        save_policy(m.dir / "best_policy.pt", m.best, cfg, observation_stats.member_stats(agent, k))
    load([m.best["policy"] for m in run.members])
    best_eval = final_returns()
    validation = validated = None
    if t.final_policy == "validated":
        validation = validate(run, last_policies, lambda: returns(4, t.validation_episodes).mean(1), load)
        chosen = [max(v, key=lambda c: c["validation_return_mean"]) for v in validation]
        load([c["policy"] for c in chosen])
        validated = final_returns()
        for k, (m, c) in enumerate(zip(run.members, chosen, strict=True)):
            save_policy(m.dir / "validated_policy.pt", c, cfg, observation_stats.member_stats(agent, k))
    summaries = []
    for k, m in enumerate(run.members):
        final = {"best_eval": best_eval, "last": last, "validated": validated}[t.final_policy][k]
        summary = {
            "algo": cfg.algo.name, "env": cfg.env.name, "seed": m.seed, "iterations": run.iteration,
            "frames": run.frames // k_members, "final_eval_episodes": t.final_eval_episodes,
            "final_policy": t.final_policy, **{f"final_return_{key}": v for key, v in final.items()},
            "last_policy_return": last[k], "best_eval_policy_return": best_eval[k],
            "best_eval_iteration": m.best["iteration"], "best_eval_return_mean": m.best["eval_return_mean"],
            **({} if validation is None else {
                "validated_policy_return": validated[k], "validated_iteration": chosen[k]["iteration"],
                "validation": [{key: v for key, v in c.items() if key not in ("policy", "networks")}
                               for c in validation[k]]}),
            "random_policy_return": run.random_return[k], "last_eval_return_mean": run.eval_mean[k].item(),
            "wall_time_s": train_time, "iterations_per_s": run.iteration / train_time, "versions": versions(),
        }
        if k_members > 1:
            summary["run_members"] = k_members  # trained with the others in one process: the wall time is shared
        write_json(m.dir / "summary.json", summary)
        plot_curve(m.dir / "metrics.csv", m.dir / "training_curve.png", title=f"Training Progress ({cfg.env.name})",
                   ylim=cfg.env.get("plot_ylim"), baseline=run.random_return[k])
        if m.logger is not None:
            m.logger.experiment.flush()
        summaries.append(summary)
    if k_members == 1:
        return summaries[0]
    finals = np.array([s["final_return_mean"] for s in summaries])
    overall = {"algo": cfg.algo.name, "env": cfg.env.name, "seeds": seeds, "final_policy": t.final_policy,
               "final_eval_episodes": t.final_eval_episodes, "final_return_mean": float(finals.mean()),
               "final_return_std": float(finals.std()), "final_return_min": float(finals.min()),
               "final_return_max": float(finals.max()), "members": {str(s["seed"]): s["final_return_mean"]
                                                                     for s in summaries},
               "iterations": run.iteration, "frames": run.frames, "wall_time_s": train_time,
               "iterations_per_s": run.iteration / train_time,
               "seed_iterations_per_s": k_members * run.iteration / train_time, "versions": versions()}
    write_json(run.dir / "run_summary.json", overall)
    return overall

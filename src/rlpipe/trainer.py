"""The generic trainer: collector -> (replay buffer) -> loss -> optimizer -> target update ->
schedules -> evaluation / logging / checkpoints. It knows no algorithm by name; the algorithm's
builder (its spec in rlpipe/algos/) builds the `Agent` it drives.

`num_seeds=K` trains K independent members of one recipe in this process (rlpipe/members.py): the
agent's networks are stacked, the envs hold every member's copies, and each member gets its own
outputs in `seed_<s>/`. One seed (K=1) writes them into the run directory itself, as always.

`train` reads in three phases: `setup` (envs, agent, collector, outputs; or a resumed checkpoint),
`loop` (the training iterations), `finish` (rlpipe/selection.py: the final evaluation of the last,
best and validated weights, and each member's summary). The run's state is rlpipe/run.py's, the
gradient step rlpipe/update.py's, the run directory and its checkpoints rlpipe/run_directory.py's,
`init_from` rlpipe/transfer.py's.
"""

from __future__ import annotations

import signal
import sys
import threading
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from types import SimpleNamespace

import torch
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from rlpipe import observation_stats, run_directory, running_norm, trackers
from rlpipe.agent import Agent
from rlpipe.algos import make_agent
from rlpipe.collectors import collector_batches
from rlpipe.config import check_config, compile_options
from rlpipe.envs import family_of, make_env, observation_size
from rlpipe.errors import ConfigError, TrainingDiverged, TrainingInterrupted, TrainingStopped
from rlpipe.evaluation import episode_returns, evaluation_seeds, random_policy
from rlpipe.members import workers_to_member_major
from rlpipe.run import Member, Run
from rlpipe.run_directory import last_checkpoint
from rlpipe.run_outputs import RUN_LOG, MetricsLog, versions
from rlpipe.seeding import SEED_OFFSETS, purpose_seeds, seed_everything, seeds_of
from rlpipe.selection import finish
from rlpipe.transfer import start_from
from rlpipe.update import loss_terms, make_advantage, make_update
from rlpipe.video import record_episodes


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


def train(cfg: DictConfig, run_dir: Path, resume: bool = False, member_seeds: list[int] | None = None,
          on_evaluate: Callable[[int, list[float]], bool] | None = None) -> dict:
    """Trains `cfg` in `run_dir`; `resume=True` continues the run there from its latest checkpoint.
    The members' seeds are `cfg.seed .. cfg.seed + cfg.num_seeds - 1` unless `member_seeds` lists
    them; the run's own random stream (exploration, replay draws, sampled actions) is seeded by
    `cfg.seed`, and member k takes its own part of every draw. `on_evaluate(iteration, members'
    mean returns)` follows every periodic evaluation; returning true stops the run (`TrainingStopped`)."""
    run = setup(cfg, run_dir, resume, member_seeds, on_evaluate)
    failed = True
    try:
        loop(run)  # stopped at the first evaluation already: one iteration, and the loop's clean exit
        if run.stopped_by == "on_evaluate":
            raise TrainingStopped(f"stopped by on_evaluate at iteration {run.iteration} ({run.frames} frames)",
                                  run.frames)
        if run.stopped_by is not None and run.iteration < run.t.iterations:
            raise TrainingInterrupted(f"{run.stopped_by} at iteration {run.iteration}: checkpoint saved; resume "
                                      f"with\n  python src/train.py resume={run_dir}",
                                      int(signal.Signals[run.stopped_by]))
        summary = finish(run)
        failed = False
        return summary
    finally:  # a tracker run ends, marked failed where it did (a resume logs on into it)
        trackers.close([m.logger for m in run.members], failed)


def setup(cfg: DictConfig, run_dir: Path, resume: bool, member_seeds: list[int] | None,
          on_evaluate: Callable[[int, list[float]], bool] | None = None) -> Run:
    check_config(cfg)
    resumed = None
    if resume:
        latest, resumed = run_directory.newest_readable_checkpoint(run_dir / "checkpoints", run_dir)
        member_seeds = resumed["member_seeds"]
        print(f"resuming {run_dir} from {latest.name} (iteration {resumed['iteration']})", file=sys.stderr)
    seeds = list(member_seeds) if member_seeds is not None else seeds_of(cfg.seed, cfg.num_seeds)
    if len(set(seeds)) != len(seeds):
        raise ConfigError(f"the members' seeds must differ: {seeds}")
    members = [Member(s, d) for s, d in zip(seeds, run_directory.member_dirs(run_dir, seeds), strict=True)]
    run_directory.prepare(run_dir, cfg, seeds, resume)
    t = SimpleNamespace(**OmegaConf.to_container(cfg.trainer))
    torch.set_num_threads(t.torch_threads)
    seed_everything(cfg.seed)

    device = cfg.get("device", "cpu")
    spec_env = make_env(cfg.env, train=True, seed=seeds[0])  # one member's env: what the networks are shaped by
    eval_env = make_env(cfg.env, train=False, seed=purpose_seeds(seeds, "eval"), num_envs=t.eval_episodes,
                        device=device)
    agent = build_agent(cfg, spec_env, seeds, t.iterations, resumed)
    refill = resumed is not None and not run_directory.load_replay(agent, run_dir / "checkpoints", resumed)
    if refill:
        print(f"resume: the replay buffer of iteration {resumed['iteration']} is not kept (only the newest "
              "checkpoint's is): random actions refill it first", file=sys.stderr)
    evaluation_transforms = observation_stats.policy_transforms(agent)
    if evaluation_transforms is not None:  # the env is built before the agent: later would shift the seeds' streams
        for transform in evaluation_transforms():
            eval_env.append_transform(transform)
    done = (resumed["iteration"], resumed["frames"]) if resumed is not None else (0, 0)
    collector, warmup_frames = build_collector(cfg, agent, seeds, t.iterations, *done, refill)
    compiled, options = t.compile and agent.compilable, compile_options(t.compile_options, t.compile_backend)
    run = Run(cfg, t, run_dir, agent, collector, eval_env, members,
              make_update(agent, compiled, options, t.compile_backend), warmup_frames, on_evaluate=on_evaluate,
              advantage=make_advantage(agent, compiled, options, t.compile_backend))
    per_member = agent.frames_per_batch * cfg.collector.get("num_workers", 1) // len(seeds)
    RUN_LOG.info(f"{'resuming' if resume else 'training'} algo={cfg.algo.name} on {cfg.env.name} "
                 f"({cfg.env.get('backend', 'gymnasium')} backend), seeds {seeds}, {t.iterations} iterations of "
                 f"{per_member} frames per member, device {device}, in {run_dir}")
    open_outputs(run, resumed)
    if resumed is None:
        first_evaluation(run)
    else:
        run.load_state_dict(resumed)
        if refill:  # the warm-up runs again from here (frames count it; iterations are unchanged)
            run.warmup_frames += run.frames
    return run


def open_outputs(run: Run, resumed: dict | None) -> None:
    """Each member's tracker run and metrics.csv. Resumed: rows logged after the checkpoint are
    dropped, as those iterations run again, and the tracker runs go on."""
    cfg, members = run.cfg, run.members
    columns = [*loss_terms(run.agent.loss), *run.agent.metrics()]
    loggers = trackers.open_trackers(cfg.logger, run.dir, run.seeds, [m.dir for m in members],
                                     {**OmegaConf.to_container(cfg, resolve=True), "versions": versions()},
                                     resumed.get("trackers") if resumed is not None else None)
    for m, logger in zip(members, loggers, strict=True):
        m.logger = logger
        m.metrics = MetricsLog(m.dir / "metrics.csv", m.logger, extra_columns=columns,
                               keep_until_iteration=resumed["iteration"] if resumed is not None else None)


def first_evaluation(run: Run) -> None:
    """A new run's iteration 0: the random policy's return (the baseline of every report), then the
    untrained agent's evaluation, its metrics row, and the clock's start."""
    t, eval_env, max_steps = run.t, run.eval_env, run.cfg.env.max_episode_steps
    if t.eval_seeds == "continued":  # older builds' protocol: the random actions drew from the run's stream
        random_returns = episode_returns(eval_env, random_policy(eval_env), max_steps, to_limit=True)
    else:
        with torch.random.fork_rng():  # the random actions leave the run's stream as it was
            random_returns = episode_returns(eval_env, random_policy(eval_env), max_steps,
                                             evaluation_seeds(run.seeds, 0, t.eval_episodes))
    run.random_return = random_returns.reshape(len(run.members), -1).mean(1).tolist()
    run.evaluate()
    run.start = time.perf_counter()
    log_row(run, None, evaluated=True, wall_time=0.0, rate=None)


def build_agent(cfg: DictConfig, spec_env, seeds: list[int], iterations: int, resumed: dict | None) -> Agent:
    """The algorithm's agent for these members (shaped by `spec_env`, closed here), its weights
    resumed or transferred (`init_from`), and the observation statistics it normalises by attached
    (resumed, transferred or measured)."""
    agent: Agent = make_agent(cfg.algo, spec_env, iterations=iterations,
                                                seeds=seeds if len(seeds) > 1 else None,
                                                device=cfg.get("device", "cpu"))
    family_of(cfg.env).prepare_agent(agent, spec_env)  # the env family's hook (Atari: its end-of-life keys)
    size = observation_size(spec_env)
    spec_env.close()
    stats = None
    if resumed is not None:
        agent.load_state_dict(resumed["agent"])
        stats = resumed["agent"].get("observation_stats")
    elif cfg.get("init_from") is not None:
        stats = start_from(agent, cfg.init_from, cfg.algo.name, cfg.get("init_from_parts", "all"))
    if stats is None and cfg.env.get("observation_stats_steps", 0) > 0:
        stats = observation_stats.measure(cfg.env, seeds, cfg.env.observation_stats_steps)
    if stats is not None:  # a transferred policy keeps the normalisation it was trained with
        if cfg.env.get("running_norm", {}).get("observation", False):
            raise ConfigError("init_from an agent with observation statistics and env.running_norm.observation=true: "
                              "its statistics hold no count to run on from; start without init_from")
        observation_stats.attach(agent, stats)
    norm = running_norm.from_config(cfg, len(seeds), size)
    if norm is not None:
        if resumed is not None:
            norm.load_state_dict(resumed["agent"]["running_norm"])
        running_norm.attach(agent, norm)
    return agent


def build_collector(cfg: DictConfig, agent: Agent, seeds: list[int], iterations: int, done_iterations: int,
                    done_frames: int, refill: bool = False):
    """The configured TorchRL collector over every member's training copies, and the warm-up's
    frames (whole batches of random frames, as the collectors round them: iterations count exactly).
    `refill`: a resumed run whose replay was not kept plays the random warm-up again."""
    # Factories, not envs: worker processes build their own, each worker's copies with their own seeds.
    num_workers = cfg.collector.get("num_workers", 1)
    train_seeds = purpose_seeds(seeds, "train")
    env_factories = [partial(make_env, cfg.env, train=True, seed=[s + w * cfg.env.num_envs for s in train_seeds],
                             policy_transforms=observation_stats.policy_transforms(agent, training=True),
                             device=cfg.get("device", "cpu"))
                     for w in range(num_workers)]
    frames_per_batch = agent.frames_per_batch * num_workers
    postproc = agent.postproc
    if len(seeds) > 1 and num_workers > 1:  # every worker steps every member's copies: regroup them by member
        postproc = partial(workers_to_member_major, members=len(seeds), then=agent.postproc)
    warmup_frames = -(-agent.init_random_frames // frames_per_batch) * frames_per_batch
    random_left = warmup_frames if refill else max(0, warmup_frames - done_frames)  # refill: all of it again
    collector = instantiate(
        cfg.collector, _convert_="all",  # the factories list stays a plain list
        create_env_fn=env_factories[0] if num_workers == 1 else env_factories,
        policy=agent.collect_policy, frames_per_batch=frames_per_batch,
        total_frames=random_left + (iterations - done_iterations) * frames_per_batch,
        init_random_frames=random_left, postproc=postproc,
    )
    return collector, warmup_frames


def log_row(run: Run, step: tuple | None, evaluated: bool, wall_time: float, rate: float | None) -> dict[str, float]:
    """One metrics row per member: its own losses (the last gradient step's total, and each term's:
    `step` is what the update returned), evaluation and frames, and the algorithm's values
    (`Agent.metrics`: one for all members, or a list with each member's own). Returns the latter's
    members' means, for the progress bar."""
    extra = run.agent.metrics()
    frames, n = run.frames // len(run.members), len(run.members)
    losses = [None] * n if step is None else step[0].tolist()
    terms = {} if step is None else {key: v.tolist() for key, v in step[1].items()}
    means, stds = (run.eval_mean.tolist(), run.eval_std.tolist()) if evaluated else ([None] * n,) * 2
    for k, (m, member_loss_value, mean, std) in enumerate(zip(run.members, losses, means, stds, strict=True)):
        own = {key: v[k] if isinstance(v, list) else v for key, v in extra.items()}
        m.metrics.log({"iteration": run.iteration, "frames": frames, "loss": member_loss_value,
                       **{key: v[k] for key, v in terms.items()}, "eval_return_mean": mean, "eval_return_std": std,
                       "wall_time_s": wall_time, "iterations_per_s": rate, **own})
    return {key: sum(v) / len(v) if isinstance(v, list) else v for key, v in extra.items()}


def loop(run: Run) -> None:
    """Collect, store, update, evaluate, log and checkpoint until the iterations are done or a
    signal asks to stop (then a checkpoint is saved at the end of the iteration in progress)."""
    agent, t = run.agent, run.t
    last_time, last_iteration = time.perf_counter(), run.iteration
    step = None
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
            if run.advantage is not None:
                batch = run.advantage(batch)
            for minibatch in agent.minibatches(batch):  # replay draws, the fresh batch, or PPO's epochs
                step = run.update(minibatch)
                loss = step[0]
                if not torch.isfinite(loss).all():  # stop before a poisoned step reaches a checkpoint
                    values = loss.item() if agent.members == 1 else loss.tolist()
                    diverged(run, f"the loss is {values}", (~torch.isfinite(loss)).nonzero()[0].item())
                if agent.after_update is not None:  # e.g. new priorities: never from a non-finite step
                    agent.after_update(minibatch)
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
                extra = log_row(run, step, evaluated, now - run.start, rate)
                bar.update(run.iteration - bar.n)
                bar.set_postfix(progress_fields(run, extra))
            if t.video_every and run.iteration % t.video_every == 0:  # only this env renders (rendering is slow)
                m = run.members[0]
                video = record_episodes(run.cfg.env, run.solo_policy(0),
                                        m.dir / "videos" / f"iter_{run.iteration:08d}", episodes=1,
                                        seed=m.seed + SEED_OFFSETS["video"],
                                        policy_transforms=observation_stats.policy_transforms(agent, member=0))
                trackers.log_video(m.logger, video["path"], run.frames // len(run.members))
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

"""A training run's state, apart from the loop that advances it (rlpipe/trainer.py) and the files
that hold it (rlpipe/run_directory.py): its members, agent, collector and evaluation env, counters
and evaluations. `state_dict` / `load_state_dict` are what a checkpoint holds and how a resumed run
gets back to it."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import torch
from omegaconf import DictConfig, OmegaConf

from rlpipe import run_directory, running_norm
from rlpipe.agent import Agent
from rlpipe.algos import make_agent
from rlpipe.envs import family_of, make_env
from rlpipe.envs.state import collector_restore, collector_snapshot
from rlpipe.evaluation import episode_returns, episode_std, evaluation_seeds
from rlpipe.members import member_state_dict
from rlpipe.run_outputs import RUN_LOG, MetricsLog
from rlpipe.seeding import rng_state, set_rng_state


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
    advantage: Any = None  # rlpipe.update.make_advantage: the agent's, compiled with the update
    _solo: Any = None

    @property
    def ckpt_dir(self) -> Path:
        return self.dir / "checkpoints"

    @property
    def seeds(self) -> list[int]:
        return [m.seed for m in self.members]

    def evaluate(self) -> None:
        """The periodic greedy evaluation of every member; keeps each member's best weights (its candidates)."""
        continued = self.t.eval_seeds == "continued"
        seeds = None if continued else evaluation_seeds(self.seeds, self.iteration, self.t.eval_episodes)
        returns = episode_returns(self.eval_env, self.agent.policy, self.cfg.env.max_episode_steps, seeds,
                                  to_limit=continued)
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
                                          "networks": self.agent.member_networks(k),
                                          **running_norm.candidate_snapshot(self.agent, k)})
                # stable: of equal evaluations the earlier stays ahead (the first maximum is the best)
                member.candidates = sorted(member.candidates, key=lambda c: -c["eval_return_mean"])[:keep]
        if self.on_evaluate is not None and self.on_evaluate(self.iteration, self.eval_mean.tolist()):
            self.stopped_by = "on_evaluate"

    def state_dict(self) -> dict[str, Any]:
        """Everything a resumed run needs, tensors and plain values only (a checkpoint's contents)."""
        cfg = self.cfg
        return {"agent": self.agent.state_dict(), "iteration": self.iteration, "frames": self.frames,
                "algo": cfg.algo.name, "env": cfg.env.name, "config": OmegaConf.to_container(cfg, resolve=True),
                "member_seeds": self.seeds, "rng": rng_state(), "candidates": [m.candidates for m in self.members],
                "last_eval": [self.eval_mean.tolist(), self.eval_std.tolist()],
                "random_return": self.random_return, "wall_time_s": time.perf_counter() - self.start,
                "envs": collector_snapshot(self.collector, self.eval_env, family_of(cfg.env)),  # None: not restorable
                "trackers": [m.logger.state_dict() if m.logger is not None else None for m in self.members]}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Puts a resumed run back where its checkpoint left it: counters, evaluations, candidates,
        wall clock, each env copy's episode (where its simulator state can be saved) and the RNG.
        The agent's own state is loaded when it is built (trainer.build_agent)."""
        self.random_return = state["random_return"]
        self.eval_mean, self.eval_std = (torch.tensor(x) for x in state["last_eval"])
        # Checkpoints written before the candidates list held each member's best alone ("best").
        n = len(self.members)
        for m, candidates, best in zip(self.members, state.get("candidates", [[]] * n),
                                       state.get("best", [None] * n), strict=True):
            m.candidates = candidates or ([best] if best is not None and best["policy"] is not None else [])
        self.start = time.perf_counter() - state["wall_time_s"]
        self.iteration, self.frames = state["iteration"], state["frames"]
        if state.get("envs") is not None:  # classic-control envs continue their episodes exactly
            collector_restore(self.collector, self.eval_env, state["envs"], family_of(self.cfg.env))
        else:
            print("resume: these envs start new episodes (their simulator state cannot be saved)", file=sys.stderr)
        set_rng_state(state["rng"])

    def checkpoint(self) -> None:
        run_directory.save_run_checkpoint(self.ckpt_dir, self.state_dict(), self.iteration, self.t.keep_checkpoints,
                                          replay_apart=getattr(self.agent.replay_buffer, "saved_apart", False))

    def solo_policy(self, k: int):
        """Member k's current policy as the one-seed network (videos: an env of one copy)."""
        if len(self.members) == 1:
            return self.agent.policy
        if self._solo is None:
            env = make_env(self.cfg.env, train=True, seed=self.members[0].seed)
            self._solo = make_agent(self.cfg.algo, env, iterations=1,
                                                           device=self.cfg.get("device", "cpu")).policy
            env.close()
        self._solo.load_state_dict(member_state_dict(self.agent.policy, k))
        return self._solo

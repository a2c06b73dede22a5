"""The end of a run: which weights it reports, and its summaries.

Each member keeps its best periodic evaluations' weights (its candidates). `trainer.final_policy`
picks what the summary reports: `best_eval` (the best periodic evaluation), `last`, or `validated`
(the candidates and the last weights re-evaluated on episodes of their own, the best of those).
Every option is then measured on the same fresh test episodes, so summary.json holds all of them.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import torch
from omegaconf import DictConfig

from rlpipe import observation_stats, running_norm
from rlpipe.envs import family_of, make_env
from rlpipe.evaluation import episode_returns, episode_std
from rlpipe.members import load_member_state_dict, member_state_dict
from rlpipe.run_directory import save_checkpoint
from rlpipe.run_outputs import plot_curve, versions, write_json
from rlpipe.seeding import purpose_seeds

if TYPE_CHECKING:
    from rlpipe.run import Run


def validate(run: Run, last_policies: list[dict], last_stats: list[dict], mean_returns: Callable[[], torch.Tensor],
             load: Callable[[list[dict]], None]) -> list[list[dict]]:
    """`trainer.final_policy=validated`: each member's candidates (its best few periodic evaluations'
    weights, and its last weights), each re-evaluated on the same `validation_episodes` episodes of
    their own (rlpipe.seeding: neither the periodic evaluations' nor the final test episodes). A
    maximum over ~150 ten-episode evaluations is mostly luck; on 50 fresh episodes the luck is
    small. Returns every member's candidates with their validation mean."""
    options = [[*m.candidates, {"eval_return_mean": run.eval_mean[k].item(), "iteration": run.iteration,
                                "policy": last_policies[k], "networks": run.agent.member_networks(k), "last": True,
                                **last_stats[k]}]
               for k, m in enumerate(run.members)]
    # Candidate j of every member at once; a member with fewer candidates repeats its last.
    for j in range(max(len(o) for o in options)):
        load([o[min(j, len(o) - 1)] for o in options])
        means = mean_returns().tolist()
        for k, o in enumerate(options):
            if j < len(o):
                o[j]["validation_return_mean"] = means[k]
    return options


def saved_stats(agent, k: int, candidate: dict) -> dict | None:
    """The frozen observation statistics member k's candidate policy reads through: under running
    statistics, those it was evaluated with (rlpipe/running_norm.py); else the run's (None without)."""
    if candidate.get("running_norm") is not None:
        return agent.running_norm.frozen_stats(candidate["running_norm"])
    return observation_stats.member_stats(agent, k)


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

    def returns(purpose: str, episodes: int) -> torch.Tensor:  # [K, episodes], the same episodes each call
        env = make_env(cfg.env, train=False, seed=purpose_seeds(seeds, purpose), num_envs=episodes,
                       policy_transforms=observation_stats.policy_transforms(agent), device=cfg.get("device", "cpu"))
        r = episode_returns(env, agent.policy, cfg.env.max_episode_steps).reshape(k_members, -1)
        env.close()
        return r

    def final_returns() -> list[dict[str, float]]:  # the test episodes (their seeds overlap validation's: seeding.py)
        return [{"mean": x.mean().item(), "std": episode_std(x).item(), "p5": x.quantile(0.05).item(),
                 "min": x.min().item(), "max": x.max().item()} for x in returns("test", t.final_eval_episodes)]

    def load(candidates: list[dict]) -> None:  # each member's candidate weights (and statistics)
        for k, c in enumerate(candidates):
            load_member_state_dict(agent.policy, k, c["policy"])
        running_norm.load_candidates(agent, candidates)

    last_policies = [member_state_dict(agent.policy, k) for k in range(k_members)]
    last_stats = [running_norm.candidate_snapshot(agent, k) for k in range(k_members)]
    last = final_returns()
    for k, m in enumerate(run.members):
        save_policy(m.dir / "best_policy.pt", m.best, cfg, saved_stats(agent, k, m.best))
    load([m.best for m in run.members])
    best_eval = final_returns()
    validation = validated = chosen = None
    if t.final_policy == "validated":
        validation = validate(run, last_policies, last_stats,
                              lambda: returns("validation", t.validation_episodes).mean(1), load)
        chosen = [max(v, key=lambda c: c["validation_return_mean"]) for v in validation]
        load(chosen)
        validated = final_returns()
        for k, (m, c) in enumerate(zip(run.members, chosen, strict=True)):
            save_policy(m.dir / "validated_policy.pt", c, cfg, saved_stats(agent, k, c))
    returns_of = {"last": last, "best_eval": best_eval, "validated": validated}
    chosen_of = None if validation is None else (validation, chosen)
    return write_summaries(run, train_time, returns_of, chosen_of)


def write_summaries(run: Run, train_time: float, returns_of: dict[str, list | None],
                    validated_by: tuple[list, list] | None) -> dict:
    """Each member's summary.json and training curve, and a several-seed run's run_summary.json.
    `returns_of`: each option's final returns per member; `validated_by`: (every member's validated
    candidates, the chosen one), with final_policy=validated."""
    cfg, t = run.cfg, run.t
    seeds, k_members = run.seeds, len(run.members)
    last, best_eval, validated = returns_of["last"], returns_of["best_eval"], returns_of["validated"]
    validation, chosen = validated_by if validated_by is not None else (None, None)
    summaries = []
    for k, m in enumerate(run.members):
        final = returns_of[t.final_policy][k]
        summary = {
            "algo": cfg.algo.name, "env": cfg.env.name, "seed": m.seed, "iterations": run.iteration,
            "frames": run.frames // k_members, "final_eval_episodes": t.final_eval_episodes,
            "final_policy": t.final_policy, **{f"final_return_{key}": v for key, v in final.items()},
            "last_policy_return": last[k], "best_eval_policy_return": best_eval[k],
            "best_eval_iteration": m.best["iteration"], "best_eval_return_mean": m.best["eval_return_mean"],
            **({} if validation is None else {
                "validated_policy_return": validated[k], "validated_iteration": chosen[k]["iteration"],
                "validation": [{key: v for key, v in c.items() if key not in ("policy", "networks", "running_norm")}
                               for c in validation[k]]}),
            "random_policy_return": run.random_return[k], "last_eval_return_mean": run.eval_mean[k].item(),
            "wall_time_s": train_time, "iterations_per_s": run.iteration / train_time,
            "frames_per_s": run.frames / k_members / train_time, "versions": versions(),
        }
        summary.update(family_of(cfg.env).summary_extras(cfg.env, final["mean"]))  # Atari: human-normalised
        if k_members > 1:
            summary["run_members"] = k_members  # trained with the others in one process: the wall time is shared
        write_json(m.dir / "summary.json", summary)
        if m.logger is not None:  # the final returns, at the step of the last metrics row
            m.logger.log_metrics({key: v for key, v in summary.items() if isinstance(v, float) and (
                key.startswith("final_return_") or key.endswith("_policy_return"))}, step=run.frames // k_members)
        plot_curve(m.dir / "metrics.csv", m.dir / "training_curve.png", title=f"Training Progress ({cfg.env.name})",
                   ylim=cfg.env.get("plot_ylim"), baseline=run.random_return[k])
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
               "seed_iterations_per_s": k_members * run.iteration / train_time,
               "frames_per_s": run.frames / train_time, "versions": versions()}
    write_json(run.dir / "run_summary.json", overall)
    return overall

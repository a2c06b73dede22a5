"""Evaluating a trained agent as src/evaluate.py does (options: conf/evaluate.yaml); here so that
`rlpipe.evaluate` runs the same code from Python. Every failure is one `AgentLoadError` line."""

from __future__ import annotations

from pathlib import Path

import torch
from omegaconf import DictConfig

from rlpipe.envs import family_of, make_env
from rlpipe.errors import AgentLoadError
from rlpipe.evaluation import episode_std, random_policy, run_episodes, successes
from rlpipe.observation_stats import policy_transforms
from rlpipe.run_outputs import versions, write_json
from rlpipe.saved_agents import PRETRAINED_DIR, load_agent
from rlpipe.seeding import SEED_OFFSETS
from rlpipe.video import record_episodes


def portable_path(checkpoint: Path, cfg: DictConfig) -> str:
    """The checkpoint as the report should name it: relative to its run, or the shipped agent's
    name; never this machine's absolute path."""
    base = Path(cfg.run) if cfg.run else PRETRAINED_DIR / cfg.pretrained
    try:
        relative = checkpoint.resolve().relative_to(base.resolve())
    except ValueError:
        try:  # a member's slice of its run's checkpoint: ../checkpoints/iter_*.pt
            return str(Path("..") / checkpoint.resolve().relative_to(base.resolve().parent))
        except ValueError:
            return str(checkpoint)
    return f"pretrained={cfg.pretrained}/{relative}" if cfg.pretrained else str(relative)


def evaluate(cfg: DictConfig) -> dict:
    """`cfg` (conf/evaluate.yaml's keys) -> the report, also written to its JSON file ("path")."""
    if cfg.policy not in ("trained", "random"):
        raise AgentLoadError(f"policy={cfg.policy!r}: use trained or random")
    if int(cfg.episodes) < 1:
        raise AgentLoadError(f"episodes={cfg.episodes}: must be >= 1")
    saved = load_agent(cfg.run, cfg.pretrained, cfg.checkpoint)
    run_cfg, agent = saved.cfg, saved.agent
    seed = run_cfg.seed + SEED_OFFSETS["test"] if cfg.seed is None else int(cfg.seed)  # the final evaluation's
    out = Path(cfg.out) if cfg.out else Path(cfg.run) if cfg.run else Path("outputs/eval") / cfg.pretrained

    env_cfg, family = run_cfg.env, family_of(run_cfg.env)
    if cfg.get("sticky_actions", False):
        env_cfg = family.sticky(env_cfg)  # one line where the family has none
    env = make_env(env_cfg, train=False, seed=seed, num_envs=cfg.episodes,
                   policy_transforms=policy_transforms(agent))
    torch.manual_seed(seed)  # the random policy's actions
    policy = agent.policy if cfg.policy == "trained" else random_policy(env)
    episodes = run_episodes(env, policy, run_cfg.env.max_episode_steps)
    env.close()
    returns = episodes["returns"]
    success = run_cfg.env.get("success")  # None where a saved config has no env.success
    report = {
        "source": str(cfg.run or f"pretrained={cfg.pretrained}"), "checkpoint": portable_path(saved.checkpoint, cfg),
        "checkpoint_iteration": saved.iteration, "policy": cfg.policy, "algo": run_cfg.algo.name,
        "env": run_cfg.env.name, "episodes": int(cfg.episodes), "seed": seed,
        "episode_seeds": [seed + i for i in range(cfg.episodes)],
        "mean": returns.mean().item(), "std": episode_std(returns).item(),
        "p5": returns.quantile(0.05).item(), "min": returns.min().item(), "max": returns.max().item(),
        "success": None if success is None else str(success),
        "success_rate": None if success is None else successes(episodes, success).float().mean().item(),
        "returns": returns.tolist(), "lengths": episodes["lengths"].tolist(), "versions": versions(),
    }
    report.update(family.report_extras(env_cfg, report, bool(cfg.get("sticky_actions", False))))
    if cfg.video:
        films = {"trained": agent.policy, "random": None} if cfg.policy == "trained" else {"random": None}
        report["videos"] = {
            name: record_episodes(run_cfg.env, actor, out / "videos" / f"{saved.checkpoint.stem}_{name}",
                                  episodes=cfg.video_episodes, seed=seed, policy_transforms=policy_transforms(agent))
            for name, actor in films.items()
        }
    path = out / f"eval_{cfg.policy}_{saved.checkpoint.stem}.json"
    write_json(path, report)
    report["path"] = str(path)
    return report

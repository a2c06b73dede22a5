"""Loading trained agents back: from a run directory (its saved config and a checkpoint), a model
folder (its config and model.safetensors, written by src/package.py) or a shipped pretrained agent.
Every way this can fail is one `AgentLoadError` line, never a traceback.

Checkpoints are read with `torch.load(weights_only=True)`, model files with safetensors: a crafted
pickle cannot run code.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from omegaconf import DictConfig

from rlpipe import observation_stats, running_norm
from rlpipe.agent import Agent
from rlpipe.algos import make_agent
from rlpipe.config import saved_config
from rlpipe.envs import make_env
from rlpipe.errors import AgentLoadError
from rlpipe.members import member_state_dict
from rlpipe.run_directory import last_checkpoint, read_checkpoint
from rlpipe.run_outputs import atomic_write

PRETRAINED_DIR = Path(__file__).resolve().parent / "pretrained"
MODEL_FILE = "model.safetensors"  # a model folder's weights (rlpipe/sharing.py writes them)


@dataclass
class SavedAgent:
    cfg: DictConfig  # the run's resolved config
    agent: Agent
    checkpoint: Path
    iteration: int | None


def pretrained_names() -> list[str]:
    return sorted(p.name for p in PRETRAINED_DIR.iterdir() if (p / "policy.pt").exists())


def is_member_dir(run_dir: Path) -> bool:
    """`seed_<s>/` of a several-seed run: its checkpoints are the run's, shared by every member."""
    return run_dir.name.startswith("seed_") and (run_dir.parent / "checkpoints").is_dir() and \
        (run_dir.parent / "config.yaml").is_file()


def resolve(run: str | None, pretrained: str | None, checkpoint: str) -> tuple[Path, Path]:
    """(directory holding config.yaml, checkpoint file) for `run=` or `pretrained=`."""
    if (run is None) == (pretrained is None):
        raise AgentLoadError("give exactly one of run=<run directory> or pretrained=<name>")
    if pretrained is not None:
        if pretrained not in pretrained_names():
            shipped = ", ".join(pretrained_names()) or "none"
            raise AgentLoadError(f"no pretrained agent {pretrained!r}; shipped: {shipped}")
        return PRETRAINED_DIR / pretrained, PRETRAINED_DIR / pretrained / "policy.pt"
    run_dir = Path(run)
    if not (run_dir / "config.yaml").is_file():
        raise AgentLoadError(f"{run_dir} is not a run directory: it has no config.yaml")
    if checkpoint == "latest":
        latest = last_checkpoint(run_dir / "checkpoints")
        if latest is None and is_member_dir(run_dir):  # its slice of the run's shared checkpoint
            latest = last_checkpoint(run_dir.parent / "checkpoints")
        if latest is None and (run_dir / MODEL_FILE).is_file():  # a model folder: its one agent
            latest = run_dir / MODEL_FILE
        if latest is None:
            raise AgentLoadError(f"{run_dir} has no checkpoint yet (checkpoints/iter_*.pt)")
        return run_dir, latest
    if checkpoint == "best":
        if not (run_dir / "best_policy.pt").is_file():
            raise AgentLoadError(f"{run_dir} has no best_policy.pt (written when training ends): "
                                 "use checkpoint=latest")
        return run_dir, run_dir / "best_policy.pt"
    if checkpoint == "validated":
        if not (run_dir / "validated_policy.pt").is_file():
            raise AgentLoadError(f"{run_dir} has no validated_policy.pt (written when a run with "
                                 "trainer.final_policy=validated ends): use checkpoint=best")
        return run_dir, run_dir / "validated_policy.pt"
    path = Path(checkpoint)
    if not path.is_file():
        raise AgentLoadError(f"checkpoint {path} does not exist")
    return run_dir, path


def initial_weights(source: str, algo: str) -> dict:
    """`init_from=`: the weights a fresh run starts from, a shipped agent's (by name) or a one-seed
    run's or member directory's best_policy.pt, trained by the same algorithm: {"policy", "networks"}
    ("networks": every network it trained, critics included; None in files saved before they were)."""
    config_dir, path = (resolve(None, source, "best") if source in pretrained_names()
                        else resolve(source, None, "best"))
    state = read_checkpoint(path)
    if state["algo"] != algo:
        raise AgentLoadError(f"{path} holds an algo={state['algo']} agent; this run trains algo={algo}")
    if "policy" not in state:
        raise AgentLoadError(f"{path} holds no policy weights")
    return {"policy": state["policy"], "networks": state.get("networks"),
            "observation_stats": state.get("observation_stats")}


def load_agent(run: str | None = None, pretrained: str | None = None, checkpoint: str = "latest") -> SavedAgent:
    config_dir, path = resolve(run, pretrained, checkpoint)
    cfg = saved_config(config_dir / "config.yaml")
    state = read_model_file(path) if path.suffix == ".safetensors" else read_checkpoint(path)
    if (state["algo"], state["env"]) != (cfg.algo.name, cfg.env.name):
        raise AgentLoadError(f"{path} holds an algo={state['algo']} agent for {state['env']}, but {config_dir} "
                             f"trains algo={cfg.algo.name} on {cfg.env.name}")
    env = make_env(cfg.env, train=True, seed=cfg.seed)
    agent: Agent = make_agent(cfg.algo, env, iterations=1)
    env.close()
    seeds = state.get("member_seeds", [])
    if len(seeds) > 1 and not is_member_dir(config_dir):
        raise AgentLoadError(f"{config_dir} trained {len(seeds)} members together: evaluate one of them, "
                             f"run={config_dir / f'seed_{seeds[0]}'} (seeds {', '.join(map(str, seeds))})")
    if len(seeds) > 1:  # a member's slice of its run's checkpoint
        state = member_slice(state, cfg, config_dir, path)
    try:
        if "agent" in state:
            agent.load_state_dict(state["agent"])
        else:
            agent.policy.load_state_dict(state["policy"])
    except (RuntimeError, KeyError, ValueError) as err:
        raise AgentLoadError(f"{path} does not fit the networks of {config_dir}/config.yaml "
                             f"({str(err).splitlines()[0]})") from None
    stats = state["agent"].get("observation_stats") if "agent" in state else state.get("observation_stats")
    if stats is None and "agent" in state:  # a training checkpoint's running statistics, as they stood
        stats = running_norm.checkpoint_stats(cfg, state["agent"], 0)
    if stats is not None:  # the policy reads its observations normalised as in training
        observation_stats.attach(agent, stats)
    return SavedAgent(cfg, agent, path, state.get("iteration"))


def write_model_file(path: Path, saved: SavedAgent) -> None:
    """A model folder's model.safetensors: the policy's tensors keyed "policy.<name>", the observation
    statistics its policy reads through (if any) "observation_stats.<loc|scale>", and algo, env and
    iteration as the file's metadata (strings: all safetensors metadata can hold)."""
    from safetensors.torch import save

    # Copies: safetensors refuses tensors that share memory, and writes CPU tensors.
    tensors = {f"policy.{key}": value.detach().cpu().clone().contiguous()
               for key, value in saved.agent.policy.state_dict().items()}
    for key, value in (observation_stats.member_stats(saved.agent, 0) or {}).items():
        tensors[f"observation_stats.{key}"] = value.cpu().contiguous()
    meta = {"library": "rlpipe", "format": "pt", "algo": saved.cfg.algo.name, "env": saved.cfg.env.name,
            "iteration": "" if saved.iteration is None else str(saved.iteration)}
    atomic_write(path, lambda f: f.write(save(tensors, metadata=meta)))


def read_model_file(path: Path) -> dict:
    """model.safetensors (`write_model_file`) as `read_checkpoint` gives a saved policy: {"policy",
    "observation_stats" (None without), "algo", "env", "iteration"}."""
    from safetensors import SafetensorError, safe_open
    from safetensors.torch import load_file

    try:
        with safe_open(str(path), "pt") as f:
            meta = f.metadata() or {}
        tensors = load_file(path)
    except (SafetensorError, OSError) as err:
        raise AgentLoadError(f"{path} is truncated or corrupted ({str(err).splitlines()[0]})") from None
    if meta.get("library") != "rlpipe" or not {"algo", "env"} <= meta.keys():
        raise AgentLoadError(f"{path} is a safetensors file but not an rlpipe model (no rlpipe metadata)")

    def part(prefix: str) -> dict:
        return {key[len(prefix):]: value for key, value in tensors.items() if key.startswith(prefix)}

    return {"policy": part("policy."), "observation_stats": part("observation_stats.") or None,
            "algo": meta["algo"], "env": meta["env"], "iteration": int(meta["iteration"]) if meta.get("iteration")
            else None}


def member_slice(state: dict, cfg: DictConfig, member_dir: Path, path: Path) -> dict:
    """Member `cfg.seed`'s policy and observation statistics from a several-seed run's training
    checkpoint, as its own best_policy.pt holds them: the run's agent is built (all members),
    loaded, and the member's weights taken out."""
    seeds = state["member_seeds"]
    if cfg.seed not in seeds:
        raise AgentLoadError(f"{path} holds members {seeds}, not {member_dir}'s seed {cfg.seed}")
    run_cfg = saved_config(member_dir.parent / "config.yaml")
    env = make_env(run_cfg.env, train=True, seed=seeds[0])
    run_agent: Agent = make_agent(run_cfg.algo, env, iterations=1, seeds=seeds)
    env.close()
    try:
        run_agent.load_state_dict(state["agent"])
    except (RuntimeError, KeyError, ValueError) as err:
        raise AgentLoadError(f"{path} does not fit the networks of {member_dir.parent}/config.yaml "
                             f"({str(err).splitlines()[0]})") from None
    k = seeds.index(cfg.seed)
    stats = state["agent"].get("observation_stats")
    return {"policy": member_state_dict(run_agent.policy, k), "algo": state["algo"], "env": state["env"],
            "iteration": state["iteration"],
            "observation_stats": running_norm.checkpoint_stats(run_cfg, state["agent"], k) if stats is None
            else {key: v[k].clone() for key, v in stats.items()}}

"""Loading trained agents back: from a run directory (its saved config and a checkpoint) or from a
shipped pretrained agent. Every way this can fail is one `AgentLoadError` line, never a traceback.

Checkpoints are read with `torch.load(weights_only=True)`: a crafted pickle cannot run code.
"""

from __future__ import annotations

import pickle
import zipfile
from dataclasses import dataclass
from pathlib import Path

from hydra.utils import get_method
from omegaconf import DictConfig

from rlpipe import observation_stats
from rlpipe.agent import Agent
from rlpipe.config import saved_config
from rlpipe.envs import make_env
from rlpipe.errors import AgentLoadError
from rlpipe.run_outputs import last_checkpoint, load_checkpoint

PRETRAINED_DIR = Path(__file__).resolve().parent / "pretrained"


@dataclass
class SavedAgent:
    cfg: DictConfig  # the run's resolved config
    agent: Agent
    checkpoint: Path
    iteration: int | None


def pretrained_names() -> list[str]:
    return sorted(p.name for p in PRETRAINED_DIR.iterdir() if (p / "policy.pt").exists())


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
        if latest is None and (run_dir.parent / "checkpoints").is_dir() and (run_dir / "best_policy.pt").is_file():
            raise AgentLoadError(f"{run_dir} is one member of a several-seed run, whose checkpoints hold all "
                                 f"members ({run_dir.parent / 'checkpoints'}): use checkpoint=best")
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


def read_checkpoint(path: Path) -> dict:
    if not zipfile.is_zipfile(path):  # torch.save writes zip archives; anything else is not ours
        with path.open("rb") as f:
            if f.read(4) == b"PK\x03\x04":  # a zip whose end (the central directory) is missing
                raise AgentLoadError(f"{path} is truncated or corrupted (an incomplete torch.save archive)")
        raise AgentLoadError(f"{path} is not a weights file (not a torch.save archive)")
    try:
        state = load_checkpoint(path, map_location="cpu")  # a run trained on a GPU loads here too
    except pickle.UnpicklingError as err:
        blocked = next((line.strip() for line in str(err).splitlines() if "GLOBAL" in line), None)
        if blocked is None:  # the pickle stream itself is damaged
            raise AgentLoadError(f"{path} is truncated or corrupted (its pickled data cannot be read)") from None
        raise AgentLoadError(f"{path} is not a weights file: it holds pickled objects that "
                             f"torch.load(weights_only=True) refuses to build. {blocked}") from None
    except Exception as err:  # a damaged archive fails in many ways (zip, pickle stream, decoding)
        first = str(err).splitlines()[0] if str(err) else ""
        raise AgentLoadError(f"{path} is truncated or corrupted ({type(err).__name__}: {first})") from None
    if not isinstance(state, dict) or not ({"policy", "agent"} & state.keys()) or "algo" not in state:
        raise AgentLoadError(f"{path} is a torch file but not an rlpipe checkpoint")
    return state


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
    state = read_checkpoint(path)
    if (state["algo"], state["env"]) != (cfg.algo.name, cfg.env.name):
        raise AgentLoadError(f"{path} holds an algo={state['algo']} agent for {state['env']}, but {config_dir} "
                             f"trains algo={cfg.algo.name} on {cfg.env.name}")
    env = make_env(cfg.env, train=True, seed=cfg.seed)
    agent: Agent = get_method(cfg.algo.builder)(cfg.algo, env, iterations=1)
    env.close()
    try:
        if "agent" in state:
            agent.load_state_dict(state["agent"])
        else:
            agent.policy.load_state_dict(state["policy"])
    except (RuntimeError, KeyError, ValueError) as err:
        raise AgentLoadError(f"{path} does not fit the networks of {config_dir}/config.yaml "
                             f"({str(err).splitlines()[0]})") from None
    stats = state["agent"].get("observation_stats") if "agent" in state else state.get("observation_stats")
    if stats is not None:  # the policy reads its observations normalised as in training
        observation_stats.attach(agent, stats)
    return SavedAgent(cfg, agent, path, state.get("iteration"))

"""The run directory's files: claiming it, its config, its checkpoints, and reading them back.

A new run claims its directory atomically (`.run`); only `resume=` continues a run there. A
checkpoint (`checkpoints/iter_*.pt`) holds everything a resumed run needs, only tensors and plain
values, written atomically and read with `torch.load(weights_only=True)`. Checkpoints written by
older builds still resume: where they lack an entry, `rlpipe.run.Run.load_state_dict` fills it in.
"""

from __future__ import annotations

import os
import pickle
import sys
import zipfile
from pathlib import Path
from typing import Any

import torch
from omegaconf import DictConfig, OmegaConf

from rlpipe.errors import AgentLoadError, ConfigError
from rlpipe.run_outputs import atomic_write


def claim(run_dir: Path) -> None:
    """A new run takes its directory for itself, atomically: a directory that holds (or is being
    given) another run is refused, never written into; only `resume=` continues a run."""
    try:
        os.close(os.open(run_dir / ".run", os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644))
    except FileExistsError:
        raise ConfigError(f"{run_dir} already holds a run: a new run never writes into it (continue that one "
                          f"with resume={run_dir}, or give this one another hydra.run.dir)") from None


def write_config(directory: Path, cfg: DictConfig) -> None:
    atomic_write(directory / "config.yaml", lambda f: f.write(OmegaConf.to_yaml(cfg, resolve=True)), mode="w")


def member_dirs(run_dir: Path, seeds: list[int]) -> list[Path]:
    """Each member's outputs: the run directory itself for one seed, `seed_<s>/` for several."""
    return [run_dir / f"seed_{s}" for s in seeds] if len(seeds) > 1 else [run_dir]


def prepare(run_dir: Path, cfg: DictConfig, seeds: list[int], resume: bool) -> None:
    """Creates (and, new, claims) the run directory; a new run writes its config, and each member of
    several its own: a one-seed run of the recipe (seed s, num_seeds 1)."""
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        if not resume:
            claim(run_dir)
            write_config(run_dir, cfg)
            for seed, d in zip(seeds, member_dirs(run_dir, seeds), strict=True) if len(seeds) > 1 else []:
                write_config(d, OmegaConf.merge(cfg, {"seed": seed, "num_seeds": 1}))
    except OSError as err:
        raise ConfigError(f"cannot write to the run directory {run_dir}: {err.strerror}") from None


def save_checkpoint(path: Path, state: dict[str, Any]) -> None:
    atomic_write(path, lambda f: torch.save(state, f))


def load_checkpoint(path: Path, map_location: str | None = None, mmap: bool = False) -> dict[str, Any]:
    # never unpickle arbitrary objects; mmap: tensors read from the file as they are used
    return torch.load(path, weights_only=True, map_location=map_location, mmap=mmap)


def last_checkpoint(ckpt_dir: Path) -> Path | None:
    """The newest `iter_*.pt` in a run's checkpoints directory (names sort by iteration)."""
    found = sorted(ckpt_dir.glob("iter_*.pt"))
    return found[-1] if found else None


def read_checkpoint(path: Path) -> dict:
    """A checkpoint or saved policy, every way it can fail as one `AgentLoadError` line."""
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


def newest_readable_checkpoint(ckpt_dir: Path, run_dir: Path) -> tuple[Path, dict]:
    """The newest checkpoint that reads back as one; a corrupt, truncated or crafted newer one is
    named in one line and set aside (renamed `*.unreadable`), and the one before it is tried."""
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


def save_run_checkpoint(ckpt_dir: Path, state: dict[str, Any], iteration: int, keep: int,
                        replay_apart: bool = False) -> None:
    """`state` (rlpipe.run.Run.state_dict) as checkpoints/iter_<iteration>.pt, written atomically; the
    oldest beyond `keep` are removed. `replay_apart`: a pixel replay of gigabytes goes to its own
    file, and only the newest checkpoint's is kept."""
    if replay_apart:
        replay = state["agent"]["replay_buffer"]
        state = {**state, "agent": {**state["agent"], "replay_buffer": None},
                 "replay_file": f"replay_{iteration:08d}.pt"}
    try:
        if replay_apart:  # first: a checkpoint never names a replay file that is not there
            save_checkpoint(ckpt_dir / state["replay_file"], replay)
        save_checkpoint(ckpt_dir / f"iter_{iteration:08d}.pt", state)
    # Full disk, lost permissions: the previous checkpoints are untouched. torch's zip writer
    # reports a full disk as a RuntimeError ("unexpected pos"), not an OSError.
    except (OSError, RuntimeError) as err:
        reason = getattr(err, "strerror", None) or str(err).strip().splitlines()[0]
        if isinstance(err, RuntimeError):
            reason = f"{reason}: the disk is probably full"
        last = last_checkpoint(ckpt_dir)
        raise OSError(f"could not save the checkpoint at iteration {iteration} in {ckpt_dir} "
                      f"({reason}); " + (f"the last good one is {last}" if last is not None else
                                         "no checkpoint has been saved yet")) from err
    for old in sorted(ckpt_dir.glob("iter_*.pt"))[:-keep]:
        old.unlink()
    if replay_apart:
        for old in sorted(ckpt_dir.glob("replay_*.pt"))[:-1]:
            old.unlink()


def load_replay(agent, ckpt_dir: Path, state: dict) -> bool:
    """Puts a checkpoint's replay file (`checkpoint`'s, for a replay saved apart) into `agent`'s
    buffer; False where only a newer checkpoint's is kept (resuming from an older one)."""
    name = state.get("replay_file")
    if name is None:
        return True
    path = ckpt_dir / name
    if not path.exists():
        return False
    # Memory-mapped: a replay of gigabytes is copied into the buffer without a second copy in memory.
    agent.replay_buffer.load_state_dict(load_checkpoint(path, map_location="cpu", mmap=True))
    return True

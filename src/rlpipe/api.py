"""The Python API, for notebooks and scripts (docs/guide/python-api.md): `rlpipe.train`,
`rlpipe.load_agent`, `rlpipe.evaluate`.

They do what src/train.py and src/evaluate.py do, with the same configs: Hydra's compose API reads
the repository's conf/, so an override means what it means on the command line. Compose sets up no
run directory, callbacks or job logging; `train` does their part itself (the run directory, its
writability, train.log). The CLI's exit codes are the exceptions of rlpipe/errors.py here, with the
same one-line messages, and nothing is printed but what training itself prints.
"""

from __future__ import annotations

import itertools
import logging
import shlex
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf, open_dict
from torchrl.envs import EnvBase, ExplorationType, TransformedEnv, set_exploration_type

from rlpipe.config import resumed_config
from rlpipe.errors import ConfigError
from rlpipe.observation_stats import policy_transforms
from rlpipe.run_outputs import RUN_LOG, failure, result_lines
from rlpipe.third_party import quiet_third_party

CONF_DIR = Path(__file__).resolve().parents[2] / "conf"  # the repository's, which src/*.py compose too
# Hydra's default job logging writes train.log in this format (the CLI's run directories).
LOG_FORMAT = "[%(asctime)s][%(name)s][%(levelname)s] - %(message)s"

quiet_third_party()


@dataclass(frozen=True)
class TrainResult:
    run_dir: Path  # everything the run wrote (docs/guide/outputs.md)
    summary: dict  # its summary.json: the final evaluation's returns, rates, library versions


def compose(config_name: str, overrides: list[str], hydra_node: bool = False) -> DictConfig:
    """conf/<config_name>.yaml with `overrides`, as the command line composes it; a composition error
    (unknown key, bad group option, unparsable override) is a `ConfigError` of Hydra's message."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    if not (CONF_DIR / f"{config_name}.yaml").is_file():
        raise ConfigError(f"the rlpipe API composes the repository's configs, but {CONF_DIR} has no "
                          f"{config_name}.yaml: use rlpipe from a checkout of the repository (pip install -e .)")
    try:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
            return hydra_compose(config_name, overrides=overrides, return_hydra_config=hydra_node)
    except (HydraException, OmegaConfBaseException) as err:
        raise ConfigError(one_line(err)) from None


def one_line(err: BaseException) -> str:
    """Hydra's message as one line: its first paragraph, the options it lists, the reason under it
    (e.g. "Could not override 'algo.gama'. To append to your config use +algo.gama=0.9 (Key 'gama'
    not in 'DQNConfig')"); without the config search path and the link to the grammar's docs."""
    paragraphs = str(err).split("\n\n")
    text = " ".join(line.strip() for line in paragraphs[0].splitlines() if line.strip()
                    and not line.startswith("See https://"))
    for paragraph in paragraphs[1:]:
        lines = paragraph.splitlines()
        if lines and lines[0].startswith("Available options"):
            options = [line.strip() for line in itertools.takewhile(lambda x: x.startswith("\t"), lines[1:])]
            text += f"; {lines[0].rstrip(':')}: {', '.join(options)}"
    if err.__cause__ is not None and str(err.__cause__).strip():
        text += f" ({str(err.__cause__).strip().splitlines()[0]})"
    override = getattr(err, "override", None)  # an unparsable override: Hydra's message names no key
    return f"cannot parse the override {override!r}: {text}" if override else text


def split(overrides: tuple[str, ...]) -> list[str]:
    """Each string split as a shell splits a command line: "algo=dqn env=cartpole" is two overrides."""
    for o in overrides:
        if not isinstance(o, str):
            raise TypeError(f"overrides are strings like 'algo=dqn env=cartpole', not {type(o).__name__}")
    return [token for o in overrides for token in shlex.split(o)]


@contextmanager
def run_log(run_dir: Path) -> Iterator[None]:
    """`<run dir>/train.log` gets `RUN_LOG` for the run's duration, as Hydra's job logging gives it
    to a CLI run (rlpipe.run_outputs.attach_run_log). Creating the directory is the writability
    check the CLI's OutputDirCheck does, as the one line `run_directory.prepare` would give."""
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        handler = logging.FileHandler(run_dir / "train.log")
    except OSError as err:
        raise ConfigError(f"cannot write to the run directory {run_dir}: {err.strerror}") from None
    handler.setFormatter(logging.Formatter(LOG_FORMAT))
    level = RUN_LOG.level
    RUN_LOG.setLevel(logging.INFO)
    RUN_LOG.addHandler(handler)
    try:
        yield
    finally:
        RUN_LOG.removeHandler(handler)
        handler.close()
        RUN_LOG.setLevel(level)


def train(*overrides: str, config: DictConfig | None = None, resume: str | Path | None = None,
          run_dir: str | Path | None = None) -> TrainResult:
    """Trains as `python src/train.py <overrides>` does: `train("algo=dqn env=cartpole",
    "trainer.iterations=2000")`, or a composed `config=`; `resume=<run dir>` continues that run in
    its directory with its saved config. The run directory is `run_dir`, else conf/config.yaml's
    `hydra.run.dir` (outputs/<date>/<time>, relative to the working directory). Raises what the CLI
    exits with: ConfigError, TrainingDiverged, CollectorFailed, TrainingInterrupted, OSError."""
    from rlpipe.trainer import train as run_training

    if resume is not None:
        if overrides or config is not None or run_dir is not None:
            raise ConfigError("resume= continues a run with its own saved config, in its own directory: "
                              "give it no overrides, config= or run_dir=")
        cfg, directory = resumed_config(resume), Path(resume)
    else:
        if config is not None and overrides:
            raise ConfigError("give overrides or config=, not both (compose the overrides into the config)")
        cfg = config if config is not None else compose("config", split(overrides), hydra_node=True)
        directory, cfg = run_dir_and_task(cfg, run_dir)
    with run_log(directory):
        try:
            summary = run_training(cfg, directory, resume=resume is not None)
        except Exception as err:
            outcome = failure(err)
            if outcome is not None:  # train.log keeps the error line, as a CLI run's does
                RUN_LOG.error(outcome[0])
            raise
        for line in result_lines(summary, directory):
            RUN_LOG.info(line)
    return TrainResult(directory, summary)


def run_dir_and_task(cfg: DictConfig, run_dir: str | Path | None) -> tuple[Path, DictConfig]:
    """(run directory, the config as the CLI's task gets it: without Hydra's node). The directory is
    `run_dir`, else the config's `hydra.run.dir`, else (composed without Hydra's node) conf/'s."""
    if run_dir is None:
        hydra = cfg.hydra if "hydra" in cfg else compose("config", [], hydra_node=True).hydra
        run_dir = hydra.run.dir  # outputs/${now:...}: resolved now
    if "hydra" in cfg:
        cfg = cfg.copy()
        with open_dict(cfg):
            del cfg["hydra"]
    return Path(run_dir), cfg


def evaluate(*, run: str | Path | None = None, pretrained: str | None = None, checkpoint: str | Path = "latest",
             episodes: int = 100, seed: int | None = None, policy: str = "trained", video: bool = False,
             video_episodes: int = 2, out: str | Path | None = None, sticky_actions: bool = False) -> dict:
    """`python src/evaluate.py` from Python (options and defaults: conf/evaluate.yaml): the report it
    writes to `<out>/eval_<policy>_<checkpoint>.json` (its "path"). Episode i is seeded seed + i; a
    bad run or checkpoint raises AgentLoadError."""
    from rlpipe.evaluate_run import evaluate as evaluate_run

    given = {"run": run, "pretrained": pretrained, "checkpoint": checkpoint, "episodes": episodes, "seed": seed,
             "policy": policy, "video": video, "video_episodes": video_episodes, "out": out,
             "sticky_actions": sticky_actions}
    return evaluate_run(OmegaConf.merge(compose("evaluate", []), {
        key: str(value) if isinstance(value, Path) else value for key, value in given.items()}))


def export(*, run: str | Path | None = None, pretrained: str | None = None, member: int | None = None,
           checkpoint: str | Path = "latest", format: str = "onnx", out: str | Path | None = None,
           overwrite: bool = False) -> dict:
    """`python src/export.py` from Python (options and defaults: conf/export.yaml): writes the
    exported policy and its check.json, and returns the check ("file": the exported file). A check
    that does not hold, or a bad run, raises AgentLoadError."""
    from rlpipe.deployment import export as export_policy

    given = {"run": run, "pretrained": pretrained, "member": member, "checkpoint": checkpoint, "format": format,
             "out": out, "overwrite": overwrite}
    return export_policy(OmegaConf.merge(compose("export", []), {
        key: str(value) if isinstance(value, Path) else value for key, value in given.items()}))


def load_agent(*, run: str | Path | None = None, pretrained: str | None = None,
               checkpoint: str | Path = "latest") -> TrainedAgent:
    """A run's agent (`run=`, at `checkpoint=` latest, best, validated or a file), a model folder's
    (`run=<folder>`, written by src/package.py) or a shipped one (`pretrained=<name>`), acting in a
    plain Gymnasium loop as it acts in the pipeline's evaluation."""
    from rlpipe.saved_agents import load_agent as load_saved

    return TrainedAgent(load_saved(None if run is None else str(run), pretrained, str(checkpoint)))


class ObservationFeed(EnvBase):
    """An env whose observation is always the one `TrainedAgent.act` was handed, with the specs of
    the run's own env: the evaluation env's transforms run on it, TorchRL stepping them, so the
    policy sees what it sees in the pipeline (bounds or statistics normalisation, a recurrent
    state's primer and InitTracker's episode starts). It never ends an episode: the caller's env does."""

    def __init__(self, like: EnvBase):
        from rlpipe.envs import env_keys

        super().__init__(batch_size=like.batch_size, device=like.device)
        self.full_observation_spec = like.full_observation_spec.clone()
        self.full_action_spec = like.full_action_spec.clone()
        self.full_reward_spec = like.full_reward_spec.clone()
        self.full_done_spec = like.full_done_spec.clone()
        self.observation_key = env_keys(like).observation
        self.observation: torch.Tensor | None = None

    def _output(self, reward: bool):
        out = self.full_done_spec.zero()  # not done
        out.update(self.full_observation_spec.zero())
        out.set(self.observation_key, self.observation)
        if reward:
            out.update(self.full_reward_spec.zero())
        return out

    def _reset(self, tensordict=None, **kwargs):
        return self._output(reward=False)

    def _step(self, tensordict):
        return self._output(reward=True)

    def _set_seed(self, seed):
        return seed


class TrainedAgent:
    """A trained policy for a plain Gymnasium loop: `act(observation)` gives the greedy
    (deterministic) action, `reset()` starts a new episode (a recurrent policy's state is zeroed)."""

    def __init__(self, saved: Any):
        from rlpipe.envs import is_discrete, make_env

        self.config: DictConfig = saved.cfg  # the run's resolved config
        self.checkpoint: Path = saved.checkpoint
        self.iteration: int | None = saved.iteration
        self.policy = saved.agent.policy  # the TorchRL module, for TensorDict use
        real = make_env(self.config.env, train=False, seed=self.config.seed, num_envs=1,
                        policy_transforms=policy_transforms(saved.agent))
        self._feed = ObservationFeed(real.base_env)
        self._env = TransformedEnv(self._feed, real.transform.clone())
        real.close()
        obs_spec = self._feed.full_observation_spec[self._feed.observation_key]
        self._obs_shape, self._obs_dtype = obs_spec.shape, obs_spec.dtype
        self._action_key = self._feed.action_key
        action = self._feed.full_action_spec[self._action_key]
        self._one_hot = type(action).__name__.startswith("OneHot")
        self._discrete = is_discrete(action)
        self._action_shape = action.shape[len(self._feed.batch_size):]
        self._td = None

    @property
    def env_id(self) -> str:
        return self.config.env.name

    def make_env(self, seed: int | None = None, render_mode: str | None = None):
        """The run's Gymnasium env (`env.name`, `env.kwargs`, `env.max_episode_steps`). `seed`: seeded
        as the pipeline seeds the env of its episode `seed` (TorchRL seeds a Gymnasium env by resetting
        it with the seed), so that its next `reset()` starts the episode `rlpipe.evaluate` runs with
        that seed."""
        import gymnasium as gym

        cfg = self.config.env
        env = gym.make(cfg.name, max_episode_steps=cfg.max_episode_steps, render_mode=render_mode,
                       **dict(cfg.get("kwargs") or {}))
        if seed is not None:
            env.reset(seed=seed)
        return env

    def reset(self) -> None:
        """A new episode: the next `act` starts it (a recurrent policy's state from zero)."""
        self._td = None

    @torch.no_grad()
    def act(self, observation) -> int | np.ndarray:
        """One observation (the env's shape) -> the greedy action as Gymnasium takes it: an int for a
        Discrete action space, a NumPy array for a Box."""
        self._feed.observation = torch.as_tensor(np.asarray(observation)).to(self._obs_dtype).reshape(
            self._obs_shape)
        if self._td is None:
            td = self._env.reset()
        else:  # as TorchRL's rollout steps: the policy's outputs (its next state) carried on
            _, td = self._env.step_and_maybe_reset(self._td)
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            self._td = self.policy(td)
        action = self._td[self._action_key]
        if self._one_hot:
            return int(action.reshape(-1, action.shape[-1]).argmax(-1).item())
        if self._discrete:
            return int(action.item())
        return action.reshape(self._action_shape).cpu().numpy()

    def __repr__(self) -> str:
        return (f"TrainedAgent(algo={self.config.algo.name}, env={self.env_id}, checkpoint={self.checkpoint}, "
                f"iteration={self.iteration})")

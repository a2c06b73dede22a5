"""Atari games (ALE v5 through ale-py) with the standard preprocessing (Mnih et al. 2015), as CleanRL's
`ppo_atari`/`dqn_atari` and SB3's `AtariWrapper` apply it to the NoFrameskip-v4 envs (`env=atari`,
conf/env/atari.yaml's `atari:` block).

The ALE env is made with `frameskip=1` and `repeat_action_probability=0`: v5's own defaults (a frame
skip of 4 without max-pooling, sticky actions 0.25) are replaced by the skip below, and sticky actions
are an evaluation column (`env.kwargs.repeat_action_probability=0.25`, Machado et al. 2018). v5's
minimal action set is kept (`full_action_space: false`), as v4's envs have it. Then, per raw frame,
inside the Gymnasium env:

- Gymnasium's `AtariPreprocessing`: 1-30 no-op frames at reset (from the env's own RNG, as SB3's
  `NoopResetEnv`), each action repeated for 4 frames with the max over the last two (SB3's
  `MaxAndSkipEnv`), grayscale, resized to 84x84 with cv2's INTER_AREA (SB3's `WarpFrame`). Not
  TorchRL's transforms: its `NoopResetEnv` steps random actions, not no-ops, and refuses batched
  envs; it has no max-pooled skip, and a skip above TorchRL would pay TorchRL's per-step cost on
  every frame; its `Resize` needs torchvision. One difference from SB3: the max is taken over the
  two grayscale frames, where SB3 takes it over RGB frames and then converts.
- `FireReset`: FIRE then action 2 after every reset and every lost life, in games whose second
  action is FIRE (SB3's `FireResetEnv`, which its `EpisodicLifeEnv` resets after a lost life).

Then TorchRL transforms (`transforms`): a channel dim and `CatFrames` (4 frames, uint8), and on the
training env only `EndOfLife` (TorchRL's `EndOfLifeTransform`, whose `end-of-life` key the value
targets read as the episode's end while the game goes on: TorchRL's form of SB3's `EpisodicLifeEnv`,
with a second key so that the 108k-frame cap still bootstraps) and `RewardClipping` to [-1, 1].
Evaluation plays full games (all lives) on the true score.

Units: an agent step is `frame_skip` (4) frames. `env.max_episode_steps` counts agent steps; the ALE
env's time limit is that many times 4 frames (27,000 x 4 = 108,000, the protocol's 30 minutes).
"""

from __future__ import annotations

import difflib
import json

import gymnasium as gym
import torch
from omegaconf import OmegaConf
from tensordict import TensorDictBase
from torchrl.envs import (
    CatFrames,
    EndOfLifeTransform,
    EnvBase,
    GymWrapper,
    RewardClipping,
    Transform,
    UnsqueezeTransform,
)

from rlpipe.envs.family import EnvFamily
from rlpipe.errors import ConfigError
from rlpipe.settings import need

END_OF_LIFE = "end-of-life"  # EndOfLifeTransform's key: a lost life or the game's end (training env only)
LIFE_TERMINATED = "end-of-life-terminated"  # a lost life or the game's termination: not its time limit


# Random and human scores per game (the human-normalised score: (score - random) / (human - random)),
# as the literature reports them: Mnih et al. 2015 (Nature, Extended Data Table 2), the values Badia
# et al. 2020 (Agent57, Table H.4) and most papers since reuse.
HUMAN_NORMALISATION = {
    "Asterix": (210.0, 8503.3), "BeamRider": (363.9, 16926.5), "Breakout": (1.7, 30.5), "Enduro": (0.0, 860.5),
    "MsPacman": (307.3, 6951.6), "Pong": (-20.7, 14.6), "Qbert": (163.9, 13455.0), "Seaquest": (68.4, 42054.7),
    "SpaceInvaders": (148.0, 1668.7),
}


def human_normalised(game: str, score: float) -> float | None:
    """(score - random) / (human - random), with Mnih et al.'s references; None for a game without."""
    if game not in HUMAN_NORMALISATION:
        return None
    random, human = HUMAN_NORMALISATION[game]
    return (score - random) / (human - random)


def games() -> list[str]:
    """The ALE games whose ROMs ale-py ships, by their Gymnasium names (`ALE/<name>-v5`)."""
    from ale_py.registration import rom_id_to_name
    from ale_py.roms import get_all_rom_ids

    return sorted(rom_id_to_name(rom) for rom in get_all_rom_ids())


def env_id(game: str) -> str:
    """`ALE/<game>-v5`, or one line for a game ale-py does not know or whose ROM is missing."""
    try:
        import ale_py
        from ale_py.registration import rom_id_to_name
        from ale_py.roms import get_all_rom_ids, get_rom_path
    except ImportError:
        raise ConfigError("env=atari needs ale-py: pip install 'gymnasium[atari]==1.4.0'") from None
    names = {rom_id_to_name(rom): rom for rom in get_all_rom_ids()}
    if game not in names:
        close = difflib.get_close_matches(game, names, n=3)
        hint = f" (did you mean {', '.join(close)}?)" if close else ""
        raise ConfigError(f"env.game={game!r} is not an ALE game{hint}; list them with: python -m rlpipe.atari")
    if get_rom_path(names[game]) is None:
        raise ConfigError(f"env.game={game!r}: ale-py {ale_py.__version__} has no ROM for it "
                          f"(ale_py/roms/{names[game]}.bin is missing)")
    gym.register_envs(ale_py)
    return f"ALE/{game}-v5"


class FireReset(gym.Wrapper):
    """Presses FIRE, then action 2, after each reset and each lost life (Breakout's ball does not
    launch otherwise), as SB3's `FireResetEnv` does on every reset of its `EpisodicLifeEnv`. The
    rewards of those steps count, so the game's score stays whole; a game that ends inside them
    ends that step."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        meanings = env.unwrapped.get_action_meanings()
        self.active = len(meanings) >= 3 and meanings[1] == "FIRE"
        self.lives = 0

    def _fire(self, obs, reward, terminated, truncated, info):
        for action in (1, 2):
            if terminated or truncated:
                break
            obs, r, terminated, truncated, info = self.env.step(action)
            reward += r
        self.lives = self.env.unwrapped.ale.lives()
        return obs, reward, terminated, truncated, info

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        if not self.active:
            return obs, info
        obs, _, terminated, truncated, info = self._fire(obs, 0.0, False, False, info)
        if terminated or truncated:  # SB3's FireResetEnv resets again
            obs, info = self.env.reset(**kwargs)
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if self.active:
            lives = self.env.unwrapped.ale.lives()
            if 0 < lives < self.lives:
                return self._fire(obs, reward, terminated, truncated, info)
            self.lives = lives
        return obs, reward, terminated, truncated, info


def make_gym_env(cfg, render_mode: str | None = None) -> gym.Env:
    """One preprocessed Gymnasium env: observations [84, 84] uint8 (the frame stack is TorchRL's)."""
    a = cfg.atari
    kwargs = dict(cfg.get("kwargs") or {})
    # obs_type grayscale: AtariPreprocessing reads the screen itself, and ALE's own RGB observation of
    # every frame would be rendered only to be thrown away.
    env = gym.make(env_id(cfg.game), max_episode_steps=cfg.max_episode_steps * a.frame_skip,
                   render_mode=render_mode, **{"obs_type": "grayscale", **kwargs})
    if env.unwrapped.get_action_meanings()[0] != "NOOP" and a.noop_max > 0:
        raise ConfigError(f"env.atari.noop_max={a.noop_max}: {cfg.game}'s first action is not NOOP; set 0")
    env = gym.wrappers.AtariPreprocessing(env, noop_max=a.noop_max, frame_skip=a.frame_skip,
                                          screen_size=a.screen_size, terminal_on_life_loss=False,
                                          grayscale_obs=True, grayscale_newaxis=False, scale_obs=False)
    return FireReset(env) if a.fire_reset else env


def transforms(cfg, train: bool, vector: bool) -> list[Transform]:
    """The TorchRL transforms after the Gymnasium env: the frame stack, and on the training env the
    end-of-life signal and clipped rewards."""
    a = cfg.atari
    out: list[Transform] = [UnsqueezeTransform(dim=-3, in_keys=["observation"], out_keys=["observation"]),
                            CatFrames(N=a.frame_stack, dim=-3, in_keys=["observation"], out_keys=["observation"])]
    if train and a.end_of_life:
        # A vector env's copies are its `envs`; one env's lives are its own.
        out.append(EndOfLife(eol_attribute=("envs." if vector else "") + "unwrapped.ale.lives"))
    if train and a.clip_rewards:
        out.append(RewardClipping(-1.0, 1.0))
    return out


class EndOfLife(EndOfLifeTransform):
    """TorchRL's EndOfLifeTransform with the episode's end split as TorchRL's losses split it.

    Its `end-of-life` is a lost life or `done`, and its `register_keys` points both `done` and
    `terminated` at it, so a game cut by the time limit (`truncated`) would be valued as if it had
    ended there. Here `terminated` reads `end-of-life-terminated` (a lost life or the game's own
    termination) and `done` keeps `end-of-life`: the value targets stop at a lost life and at a
    game over, and bootstrap at the time limit, as they do on every other env."""

    def __init__(self, eol_attribute: str):
        super().__init__(eol_key=END_OF_LIFE, eol_attribute=eol_attribute)
        self.out_keys = [*self.out_keys, LIFE_TERMINATED]

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        lives_before = tensordict.get(self.lives_key)
        next_tensordict = super()._step(tensordict, next_tensordict)
        terminated = next_tensordict.get("terminated")
        lost = (next_tensordict.get(self.lives_key) < lives_before).reshape(terminated.shape)
        return next_tensordict.set(LIFE_TERMINATED, lost | terminated)

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        tensordict_reset = super()._reset(tensordict, tensordict_reset)
        return tensordict_reset.set(LIFE_TERMINATED, torch.zeros_like(tensordict_reset.get(self.eol_key)))

    def transform_observation_spec(self, observation_spec):
        observation_spec = super().transform_observation_spec(observation_spec)
        observation_spec[LIFE_TERMINATED] = observation_spec[self.eol_key].clone()
        return observation_spec

    def register_keys(self, loss_or_advantage) -> None:
        loss_or_advantage.set_keys(done=self.eol_key, terminated=LIFE_TERMINATED)


def end_of_life(env) -> EndOfLife | None:
    """The training env's end-of-life transform, if it has one (`register_keys` points a loss or a
    value estimator at its key)."""
    transform = getattr(env, "transform", None)
    for t in (transform if transform is not None else []):
        if isinstance(t, EndOfLife):
            return t
    return None


class Atari(EnvFamily):
    name = "atari"

    def claims(self, cfg) -> bool:
        return getattr(cfg, "atari", None) is not None

    def rules(self, cfg, prefix: str) -> None:
        need(cfg.game is not None, f"{prefix}game", cfg.game, "an ALE game's name with env.atari set")
        need(cfg.name == env_id(cfg.game), f"{prefix}name", cfg.name, f"{env_id(cfg.game)} for env.game")
        need(cfg.backend == "gymnasium", f"{prefix}backend", cfg.backend, "gymnasium for an Atari game")

    def gym_env(self, cfg, render_mode: str | None) -> gym.Env:
        return make_gym_env(cfg, render_mode)

    def base_env(self, cfg, num_envs: int, render_mode: str | None, device) -> EnvBase:
        if num_envs == 1:
            return GymWrapper(make_gym_env(cfg, render_mode), categorical_action_encoding=True)
        return super().base_env(cfg, num_envs, render_mode, device)

    def transforms(self, cfg, base: EnvBase, train: bool, copies: int) -> list[Transform]:
        return transforms(cfg, train, vector=copies > 1)

    def deployment_metadata(self, cfg) -> dict[str, str]:
        """The preprocessing before the graph's frame stack (`make_gym_env`), as JSON."""
        a = cfg.atari
        return {"atari": json.dumps({"id": env_id(cfg.game), "noop_max": a.noop_max, "frame_skip": a.frame_skip,
                                     "screen_size": a.screen_size, "frame_stack": a.frame_stack,
                                     "fire_reset": a.fire_reset})}

    def prepare_agent(self, agent, train_env: EnvBase) -> None:
        """A lost life ends the value targets' episode: whatever reads episode ends (the loss, or the
        value estimator the algorithm runs itself) reads the end-of-life keys."""
        lives = end_of_life(train_env)
        if lives is not None:
            for reader in agent.episode_end_readers or [agent.loss]:
                lives.register_keys(reader)

    def summary_extras(self, cfg, final_return: float) -> dict:
        return {"final_human_normalised": human_normalised(cfg.game, final_return)}  # Mnih et al.'s references

    def report_extras(self, cfg, report: dict, sticky_actions: bool) -> dict:
        """Whole games: lengths in agent steps, and in frames (frame_skip each)."""
        return {"sticky_actions": sticky_actions, "human_normalised": human_normalised(cfg.game, report["mean"]),
                "frames": [cfg.atari.frame_skip * n for n in report["lengths"]]}

    def frames_label(self, cfg) -> str:
        return f"Agent steps ({cfg.atari.get('frame_skip', 4)} Atari frames each)"

    def sticky(self, cfg):
        """The evaluation column with sticky actions (repeat_action_probability 0.25, Machado et al. 2018)."""
        return OmegaConf.merge(cfg, {"kwargs": {"repeat_action_probability": 0.25}})


FAMILY = Atari()


if __name__ == "__main__":  # python -m rlpipe.atari: the games env.game takes
    print("\n".join(games()))

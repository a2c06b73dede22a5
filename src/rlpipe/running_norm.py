"""Running observation and reward normalisation per member (`env.running_norm`), as SB3's
`VecNormalize` (and CleanRL's `NormalizeObservation` + `NormalizeReward`) do it, which RL Zoo's and
CleanRL's PPO on MuJoCo use:

- observations: (obs - mean) / sqrt(var + eps), clipped to +-clip_observation, with mean and var
  running over every observation the member's training copies step into;
- rewards: r / sqrt(var_R + eps), clipped to +-clip_reward, where var_R runs over each copy's
  discounted return R <- gamma * R + r (R restarts at 0 when its episode ends).

The statistics are SB3's `RunningMeanStd` (float64, count starting at 1e-4, batches merged by Chan
et al.'s parallel update), one set per member: member k's come from its own copies alone, so a
member's numbers do not depend on the others'. Only the training env updates them and only it
scales rewards; the evaluation envs, videos and saved agents normalise observations by the
statistics as they stand (frozen), and see the true reward. A periodic evaluation's candidate
weights keep the statistics they were evaluated with (`snapshot`), and `best_policy.pt` saves those
as the frozen `observation_stats` every loader already reads (rlpipe/observation_stats.py).

TorchRL's `VecNorm` (VecNormV2 in torchrl 0.14) falls short here (`python benchmarks/vecnorm_members.py`
shows it): it keeps one statistic per env copy, not per member, so a member's copies normalise
differently and an evaluation env with another copy count has none to use; its exponential moving
average (no bias correction) starts from 0, so early statistics are far from the copies' true ones;
and its reward normalisation divides by the reward's own std, not the discounted return's, which is
not what the recipes use.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
from omegaconf import DictConfig
from tensordict import TensorDictBase
from torchrl.envs import Transform

from rlpipe.agent import Agent
from rlpipe.envs.keys import EnvKeys

STATE_KEYS = ("obs_mean", "obs_var", "obs_count", "ret_mean", "ret_var", "ret_count", "returns")


class RunningNorm:
    """Every member's running statistics ([K, D] observations, [K] returns, as float64) and each
    training copy's discounted return ([K, copies]). A plain object of tensors: its state dict
    is those tensors, loadable with `torch.load(weights_only=True)`."""

    def __init__(self, members: int, size: int, copies: int, *, observation: bool, reward: bool, gamma: float,
                 clip_observation: float = 10.0, clip_reward: float = 10.0, epsilon: float = 1e-8):
        self.observation, self.reward, self.gamma = observation, reward, gamma
        self.clip_observation, self.clip_reward, self.epsilon = clip_observation, clip_reward, epsilon
        f64 = torch.float64
        self.obs_mean, self.obs_var = torch.zeros(members, size, dtype=f64), torch.ones(members, size, dtype=f64)
        self.obs_count = torch.full((members,), 1e-4, dtype=f64)  # SB3's RunningMeanStd(epsilon=1e-4)
        self.ret_mean, self.ret_var = torch.zeros(members, dtype=f64), torch.ones(members, dtype=f64)
        self.ret_count = torch.full((members,), 1e-4, dtype=f64)
        self.returns = torch.zeros(members, copies, dtype=f64)

    @property
    def members(self) -> int:
        return self.obs_mean.shape[0]

    def state_dict(self) -> dict[str, torch.Tensor]:
        return {key: getattr(self, key).clone() for key in STATE_KEYS}

    def load_state_dict(self, state: dict[str, torch.Tensor]) -> None:
        for key in STATE_KEYS:
            getattr(self, key).copy_(state[key])

    def snapshot(self, k: int) -> dict[str, torch.Tensor]:
        """Member k's observation statistics now: what a candidate's weights were evaluated with."""
        return {"obs_mean": self.obs_mean[k].clone(), "obs_var": self.obs_var[k].clone()}

    def load_snapshot(self, k: int, snapshot: dict[str, torch.Tensor]) -> None:
        self.obs_mean[k], self.obs_var[k] = snapshot["obs_mean"], snapshot["obs_var"]

    def frozen_stats(self, snapshot: dict[str, torch.Tensor]) -> dict[str, torch.Tensor] | None:
        """A snapshot as the frozen `observation_stats` saved agents carry ([D] each, float32); None
        with rewards alone (the policy reads raw observations)."""
        if not self.observation:
            return None
        return {"loc": snapshot["obs_mean"].float(), "scale": (snapshot["obs_var"] + self.epsilon).sqrt().float(),
                "clip": torch.tensor([self.clip_observation])}

    def update_observations(self, obs: torch.Tensor) -> None:
        """obs [K, n, D]: each member's n new observations."""
        self.obs_mean, self.obs_var, self.obs_count = _merge(self.obs_mean, self.obs_var, self.obs_count,
                                                             obs.mean(1), obs.var(1, unbiased=False), obs.shape[1])

    def normalise_observations(self, obs: torch.Tensor, members: slice) -> torch.Tensor:
        """obs [k, n, D] of the members `members`: float64 in, the caller's dtype out."""
        mean, var = self.obs_mean[members, None], self.obs_var[members, None]
        return ((obs - mean) / (var + self.epsilon).sqrt()).clamp(-self.clip_observation, self.clip_observation)

    def scale_rewards(self, reward: torch.Tensor, done: torch.Tensor) -> torch.Tensor:
        """reward, done [K, copies]: the rewards divided by the std of the discounted returns, which
        this step updates (each copy's return restarts after its episode ends)."""
        self.returns = self.returns * self.gamma + reward
        self.ret_mean, self.ret_var, self.ret_count = _merge(self.ret_mean, self.ret_var, self.ret_count,
                                                             self.returns.mean(1), self.returns.var(1, unbiased=False),
                                                             self.returns.shape[1])
        scaled = (reward / (self.ret_var[:, None] + self.epsilon).sqrt()).clamp(-self.clip_reward, self.clip_reward)
        self.returns = self.returns.masked_fill(done, 0.0)
        return scaled


def _merge(mean, var, count, batch_mean, batch_var, batch_count: int):
    """SB3's `RunningMeanStd.update_from_moments` (Chan et al.'s parallel variance), per member."""
    delta = batch_mean - mean
    total = count + batch_count
    shape = (-1, *([1] * (mean.dim() - 1)))  # the counts [K] against [K, D] moments
    c, n = count.reshape(shape), total.reshape(shape)
    m2 = var * c + batch_var * batch_count + delta.square() * c * batch_count / n
    return mean + delta * batch_count / n, m2 / n, total


class MemberRunningNorm(Transform):
    """Normalises each member's observations by its running statistics, as an env transform on
    member-major copies ([K * copies, D], read as [K, copies, D]). `training`: the training env,
    which updates the statistics with every step's observations and scales its rewards too;
    otherwise frozen, observations only. `members`: the members this env holds (a video: one)."""

    def __init__(self, norm: RunningNorm, training: bool, keys: EnvKeys, members: slice | None = None):
        super().__init__(in_keys=[keys.observation], out_keys=[keys.observation])
        self.keys, self.norm, self.training_env = keys, norm, training
        self.members = members if members is not None else slice(0, norm.members)

    def _normalise(self, obs: torch.Tensor, update: bool) -> torch.Tensor:
        if not self.norm.observation:
            return obs
        k = len(range(*self.members.indices(self.norm.members)))
        x = obs.reshape(k, -1, obs.shape[-1]).double()
        if update:
            self.norm.update_observations(x)
        return self.norm.normalise_observations(x, self.members).to(obs.dtype).reshape(obs.shape)

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        keys = self.keys
        next_tensordict.set(keys.observation, self._normalise(next_tensordict.get(keys.observation), self.training_env))
        if self.training_env and self.norm.reward:
            reward = next_tensordict.get(keys.reward)
            members = self.norm.members
            done = next_tensordict.get(keys.done).reshape(members, -1)
            scaled = self.norm.scale_rewards(reward.reshape(members, -1).double(), done)
            next_tensordict.set(keys.reward, scaled.to(reward.dtype).reshape(reward.shape))
        return next_tensordict

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        # Reset observations are normalised, not counted: the statistics run over stepped-into
        # observations (SB3 counts the first reset's too; 1 per copy against 1,000 per episode).
        observation = self.keys.observation
        tensordict_reset.set(observation, self._normalise(tensordict_reset.get(observation), False))
        return tensordict_reset


def from_config(cfg: DictConfig, members: int, size: int) -> RunningNorm | None:
    """The run's statistics (`cfg.env.running_norm`), or None with both normalisations off."""
    c = cfg.env.get("running_norm")  # None where a saved config has none
    if c is None or not (c.observation or c.reward):
        return None
    return RunningNorm(members, size, cfg.env.num_envs, observation=c.observation, reward=c.reward,
                       gamma=c.gamma if c.gamma is not None else cfg.algo.gamma, clip_observation=c.clip_observation,
                       clip_reward=c.clip_reward, epsilon=c.epsilon)


def checkpoint_stats(cfg: DictConfig, agent_state: dict, k: int) -> dict[str, torch.Tensor] | None:
    """Member k's frozen observation statistics from a training checkpoint's agent state (None
    without running observation statistics): what evaluating that checkpoint normalises by."""
    state = agent_state.get("running_norm")
    if state is None:
        return None
    norm = from_config(cfg, *state["obs_mean"].shape)
    norm.load_state_dict(state)
    return norm.frozen_stats(norm.snapshot(k))


def candidate_snapshot(agent: Agent, k: int) -> dict:
    """What a periodic evaluation's candidate weights keep besides them: member k's statistics."""
    return {} if agent.running_norm is None else {"running_norm": agent.running_norm.snapshot(k)}


def load_candidates(agent: Agent, candidates: list[dict]) -> None:
    """Puts each member's candidate statistics back (an evaluation of candidate weights)."""
    if agent.running_norm is not None:
        for k, c in enumerate(candidates):
            if "running_norm" in c:
                agent.running_norm.load_snapshot(k, c["running_norm"])


def transforms(norm: RunningNorm, training: bool, members: slice | None, keys: EnvKeys,
               algorithm: Callable | None) -> list[Transform]:
    """The envs' transforms (observation_stats.policy_transforms makes the factory): the normaliser
    (updated by the training env's alone), then the algorithm's own."""
    return [MemberRunningNorm(norm, training, keys, members), *(algorithm() if algorithm is not None else [])]


def attach(agent: Agent, norm: RunningNorm) -> None:
    """The agent's running statistics, which every env its policy acts in normalises by, and the
    training env updates (observation_stats.policy_transforms)."""
    agent.running_norm = norm

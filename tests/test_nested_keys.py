"""Keys come from the env's specs (rlpipe/envs/keys.py): a toy env family, registered from this
file, keeps its observation and reward under `("agents", ...)` as a multi-agent env does, and the
unchanged trainer trains DQN and PPO on it with two members, evaluates with the nested reward and
stores nested transitions."""

from __future__ import annotations

import json

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from conftest import compose_config
from rlpipe.envs import EnvKeys, env_keys, make_env, registry
from rlpipe.envs.family import EnvFamily
from rlpipe.errors import ConfigError

GOAL = 3  # steps right from the start: the best return is -GOAL


class NestedCorridor(EnvBase):
    """Step left or right along a corridor, -1 a step, until the goal (terminated) or the time
    limit (truncated). The observation (position and time, scaled) and the reward sit under
    `agents`; the end flags at the root."""

    def __init__(self, num_envs: int, max_episode_steps: int):
        super().__init__(batch_size=[num_envs])
        n = num_envs
        self.full_observation_spec = Composite(
            agents=Composite(observation=Unbounded((n, 2)), shape=(n,)), shape=(n,))
        self.full_action_spec = Composite(action=Categorical(2, shape=(n,)), shape=(n,))
        self.full_reward_spec = Composite(agents=Composite(reward=Unbounded((n, 1)), shape=(n,)), shape=(n,))
        flag = Categorical(2, shape=(n, 1), dtype=torch.bool)
        self.full_done_spec = Composite(done=flag, terminated=flag.clone(), truncated=flag.clone(), shape=(n,))
        self.max_episode_steps = max_episode_steps
        self.position = torch.zeros(n)
        self.steps = torch.zeros(n)

    def _observation(self) -> torch.Tensor:
        return torch.stack([self.position / GOAL, self.steps / self.max_episode_steps], -1)

    def _reset(self, tensordict=None, **kwargs):
        fresh = tensordict.get("_reset", None) if tensordict is not None else None
        fresh = torch.ones(self.batch_size, dtype=torch.bool) if fresh is None else fresh.reshape(self.batch_size)
        self.position = torch.where(fresh, 0.0, self.position)
        self.steps = torch.where(fresh, 0.0, self.steps)
        flags = torch.zeros(*self.batch_size, 1, dtype=torch.bool)
        return TensorDict({("agents", "observation"): self._observation(), "done": flags,
                           "terminated": flags.clone(), "truncated": flags.clone()}, batch_size=self.batch_size)

    def _step(self, tensordict):
        move = torch.where(tensordict["action"] == 1, 1.0, -1.0)
        self.position = (self.position + move).clamp_min(0.0)
        self.steps = self.steps + 1
        terminated = (self.position >= GOAL)[:, None]
        truncated = (self.steps >= self.max_episode_steps)[:, None] & ~terminated
        return TensorDict({("agents", "observation"): self._observation(),
                           ("agents", "reward"): -torch.ones(*self.batch_size, 1),
                           "done": terminated | truncated, "terminated": terminated, "truncated": truncated},
                          batch_size=self.batch_size)

    def _set_seed(self, seed):  # deterministic: the policy's draws are all the randomness
        return seed


class NestedToy(EnvFamily):
    name = "nested_toy"

    def claims(self, cfg) -> bool:
        return cfg.name == "NestedCorridor"

    def rules(self, cfg, prefix: str) -> None:
        """Nothing to check: the corridor takes no id or kwargs."""

    def base_env(self, cfg, num_envs, render_mode, device) -> EnvBase:
        return NestedCorridor(num_envs, cfg.max_episode_steps)

    def snapshot(self, env):  # no exact resume: its state lives in the env object
        return None


@pytest.fixture
def nested_family(monkeypatch):
    monkeypatch.setattr(registry, "FAMILIES", list(registry.FAMILIES))  # the registration is this test's only
    registry.register(NestedToy())
    yield


ENV = ["env=cartpole", "env.name=NestedCorridor", "env.max_episode_steps=10", "env.num_envs=2"]
SHORT = ["num_seeds=2", "trainer.eval_every=4", "trainer.log_every=4", "trainer.eval_episodes=2",
         "trainer.final_eval_episodes=2", "trainer.validation_episodes=2", "trainer.validation_candidates=2",
         "trainer.compile=false", "trainer.progress_bar=false"]


def test_the_keys_come_from_the_specs(nested_family):
    cfg = compose_config(["algo=dqn", *ENV])
    keys = env_keys(make_env(cfg.env, train=True, seed=0))
    assert keys == EnvKeys(observation=("agents", "observation"), action="action", reward=("agents", "reward"),
                           done="done", terminated="terminated", truncated="truncated")
    assert not keys.flat
    assert env_keys(make_env(compose_config(["algo=dqn", "env=cartpole"]).env, train=True, seed=0)).flat


@pytest.mark.parametrize("algo", [
    ["algo=dqn", "trainer.iterations=12", "algo.init_random_frames=16", "algo.frames_per_batch=4",
     "algo.batch_size=8", "algo.n_steps=1"],
    ["algo=ppo", "trainer.iterations=8", "algo.num_steps=8", "algo.batch_size=8", "collector=sync"],
], ids=["dqn", "ppo"])
def test_dqn_and_ppo_train_on_nested_keys(tmp_path, nested_family, algo):
    from rlpipe.trainer import train

    cfg = compose_config([*algo, *ENV, *SHORT])
    summary = train(cfg, tmp_path / "run")
    assert sorted(summary["members"]) == ["0", "1"]
    for seed in (0, 1):
        member = tmp_path / "run" / f"seed_{seed}"
        rows = (member / "metrics.csv").read_text().splitlines()
        header = rows[0].split(",")
        returns = [float(r.split(",")[header.index("eval_return_mean")]) for r in rows[1:]]
        # Read from ("next", "agents", "reward"): -1 a step, from the goal's -3 to the time limit's -10.
        assert returns and all(-10.0 <= r <= -GOAL for r in returns)
        assert json.loads((member / "summary.json").read_text())["iterations"] == cfg.trainer.iterations


def test_the_replay_stores_the_nested_transitions(nested_family):
    from rlpipe.algos import make_agent

    cfg = compose_config(["algo=dqn", *ENV, "algo.n_steps=1"])
    env = make_env(cfg.env, train=True, seed=0)
    agent = make_agent(cfg.algo, env, iterations=10)
    assert agent.keys.reward == ("agents", "reward")
    assert agent.loss.tensor_keys.reward == ("agents", "reward")
    batch = env.rollout(5, agent.collect_policy, break_when_any_done=False)
    agent.replay_buffer.extend(agent.postproc(batch))
    stored = agent.replay_buffer[:]
    assert set(stored.keys(True, True)) >= {("agents", "observation"), ("next", "agents", "reward"),
                                            ("next", "agents", "observation"), ("next", "terminated")}
    loss = agent.loss(agent.replay_buffer.sample())  # the TD target reads the nested reward
    assert torch.isfinite(loss["loss"]).all()


def test_n_step_returns_on_nested_keys_are_refused_in_one_line(nested_family):
    from rlpipe.algos import make_agent

    cfg = compose_config(["algo=dqn", *ENV, "algo.n_steps=3"])
    with pytest.raises(ConfigError, match="algo.n_steps=3: n-step returns"):
        make_agent(cfg.algo, make_env(cfg.env, train=True, seed=0), iterations=10)

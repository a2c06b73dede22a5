"""A new algorithm is one package, one registry line and one YAML: here, all three from this test
file (TorchRL's `ReinforceLoss` with a value baseline), registered with `rlpipe.algos.register` and
trained by the unchanged trainer, with two members, its capabilities asked of its spec."""

from __future__ import annotations

import json
from dataclasses import dataclass

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.config_store import ConfigStore

from conftest import CONF
from rlpipe.algos import ALGORITHMS, AlgorithmSpec, register
from rlpipe.algos.shared_config import ActorConfig, AlgoConfig, CriticConfig
from rlpipe.errors import ConfigError
from rlpipe.settings import count, nested, setting


@dataclass
class ReinforceConfig(AlgoConfig):
    name: str = "reinforce"
    num_steps: int = setting(16, count(1))  # steps per env copy per batch
    actor: ActorConfig = nested(ActorConfig, num_cells=[32], lr=1e-3)
    critic: CriticConfig = nested(CriticConfig, num_cells=[32], lr=1e-3)


def make_agent(cfg, env, iterations, seeds=None, device="cpu"):
    from torchrl.objectives import ReinforceLoss, ValueEstimators

    from rlpipe.agent import Agent
    from rlpipe.policies import actor_critic
    from rlpipe.schedules import adam_with_decay

    members = 1 if seeds is None else len(seeds)
    actor, critic = actor_critic(cfg, env, seeds)
    loss = ReinforceLoss(actor, critic, loss_critic_type="l2", reduction="none")
    loss.make_value_estimator(ValueEstimators.TD1, gamma=cfg.gamma)
    groups = [{"params": list(actor.parameters()), "lr": cfg.actor.lr},
              {"params": list(critic.parameters()), "lr": cfg.critic.lr}]
    optimizer, schedules = adam_with_decay(groups, cfg.lr_end_factor, iterations)
    return Agent(policy=actor, collect_policy=actor, loss=loss, optimizer=optimizer, schedules=schedules,
                 frames_per_batch=cfg.num_steps * env.batch_size.numel() * members, members=members)


SPEC = AlgorithmSpec(name="reinforce", config=ReinforceConfig, builder=f"{__name__}:make_agent", on_policy=True,
                     action_spaces=("discrete",), compiled_rollout=False)


@pytest.fixture(scope="module")
def reinforce():
    register(SPEC)
    # conf/algo/reinforce.yaml's part: the group option, from its schema
    ConfigStore.instance().store(group="algo", name="reinforce", node={"defaults": ["reinforce_schema"]})
    yield SPEC
    ALGORITHMS.pop("reinforce")


def compose_toy(overrides):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose("config", overrides=["algo=reinforce", "env=cartpole", *overrides])


def test_a_registered_algorithm_trains_in_the_trainer_with_two_members(tmp_path, reinforce):
    from rlpipe.trainer import train

    cfg = compose_toy(["num_seeds=2", "trainer.iterations=6", "trainer.eval_every=3", "trainer.log_every=3",
                       "trainer.eval_episodes=2", "trainer.final_eval_episodes=2", "trainer.validation_episodes=2",
                       "trainer.compile=false", "trainer.progress_bar=false"])
    summary = train(cfg, tmp_path / "run")
    assert sorted(summary["members"]) == ["0", "1"]
    for seed in (0, 1):
        member = json.loads((tmp_path / "run" / f"seed_{seed}" / "summary.json").read_text())
        assert member["algo"] == "reinforce" and member["iterations"] == 6
        rows = (tmp_path / "run" / f"seed_{seed}" / "metrics.csv").read_text().splitlines()
        assert rows[0].startswith("iteration,") and rows[0].endswith("loss_actor,loss_value") and len(rows) == 4


def test_its_spec_decides_what_it_may_do(reinforce):
    from rlpipe.config import check_config

    # on-policy: running normalisation is allowed; no compiled rollout: refused by the spec, not by name
    check_config(compose_toy(["env.running_norm.observation=true"]))
    with pytest.raises(ConfigError, match="algo=reinforce does not train on"):
        check_config(compose_toy(["collector=rollout"]))
    with pytest.raises(ConfigError, match="algo.name='nothing' is out of range: it must be dqn, .*reinforce"):
        check_config(compose_toy(["algo.name=nothing"]))


def test_an_env_of_actions_it_does_not_take_is_one_line(reinforce):
    from rlpipe.algos import make_agent as make
    from rlpipe.envs import make_env

    cfg = compose_toy(["env=pendulum"])
    env = make_env(cfg.env, train=True, seed=0)
    with pytest.raises(ConfigError, match=r"algo=reinforce needs a discrete action space; this env's actions are "
                                          r"continuous \(use algo=a2c or algo=ppo or algo=sac or algo=td3\)"):
        make(cfg.algo, env, iterations=1)
    env.close()

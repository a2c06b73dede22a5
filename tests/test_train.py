"""End-to-end runs: every output of a run, determinism, checkpoints, and a short learning test."""

from __future__ import annotations

import json

import pytest
import torch
from omegaconf import OmegaConf

from conftest import CONF, ROOT, SMALL, compose_config, flatten, run_train
from rlpipe.run_directory import load_checkpoint
from rlpipe.run_outputs import METRIC_COLUMNS, read_metrics
from rlpipe.trainer import train


def test_end_to_end_run_leaves_every_output(tmp_path):
    run = tmp_path / "run"
    proc = run_train([*SMALL, "logger=tensorboard", f"hydra.run.dir={run}"], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "final greedy return over 3 episodes" in proc.stdout

    assert (run / ".hydra" / "config.yaml").exists()
    resolved = (run / "config.yaml").read_text()
    assert "${" not in resolved and "MountainCar-v0" in resolved

    rows = read_metrics(run / "metrics.csv")
    assert list(rows[0]) == [*METRIC_COLUMNS, "epsilon"]  # then the algorithm's own
    assert [r["iteration"] for r in rows] == [0, 50, 100, 150, 200, 250, 300]
    evals = [r for r in rows if r["eval_return_mean"] is not None]
    assert [r["iteration"] for r in evals] == [0, 100, 200, 300]
    assert all(-200 <= r["eval_return_mean"] <= 0 for r in evals)
    assert all(r["loss"] is not None and r["loss"] >= 0 for r in rows[1:])
    assert rows[-1]["frames"] == 200 + 300 * 4
    assert all(0 < r["epsilon"] <= 1 for r in rows)
    assert all(r["iterations_per_s"] > 0 for r in rows[1:])

    assert list((run / "tensorboard").rglob("events.out.tfevents.*"))
    png = (run / "training_curve.png").read_bytes()
    assert png.startswith(b"\x89PNG") and len(png) > 5000

    summary = json.loads((run / "summary.json").read_text())
    assert summary["final_eval_episodes"] == 3 and -200 <= summary["final_return_mean"] <= 0
    assert summary["random_policy_return"] == -200  # MountainCar's random car never gets up
    assert summary["iterations"] == 300 and summary["wall_time_s"] > 0 and summary["iterations_per_s"] > 0
    assert set(summary["versions"]) >= {"torch", "torchrl", "tensordict", "gymnasium"}
    # Both the last and the best evaluated weights are evaluated on the same final episodes.
    assert summary["final_policy"] == "validated"
    assert summary["final_return_mean"] == summary["validated_policy_return"]["mean"]
    assert summary["best_eval_iteration"] in (0, 100, 200, 300)
    assert -200 <= summary["last_policy_return"]["mean"] <= 0
    best = load_checkpoint(run / "best_policy.pt")
    assert best["iteration"] == summary["best_eval_iteration"] and "module.0.module.0.weight" in best["policy"]

    ckpts = sorted((run / "checkpoints").glob("iter_*.pt"))
    assert [p.name for p in ckpts] == ["iter_00000200.pt", "iter_00000300.pt"]
    state = load_checkpoint(ckpts[-1])  # weights_only=True
    assert state["iteration"] == 300 and state["algo"] == "dqn" and state["env"] == "MountainCar-v0"
    loss_state = state["agent"]["loss"]
    assert any("target_value_network_params" in k for k in loss_state)
    assert state["agent"]["optimizer"]["state"]  # Adam moments are saved
    assert not list(run.rglob("*.tmp"))


# DQN on CartPole with the generic layout (4 frames, 1 update per iteration), not its tuned config's
# 256-frame, 128-update iterations: small and quick.
GENERIC_DQN = ["algo.frames_per_batch=4", "algo.updates_per_batch=1", "algo.q_network.num_cells=[64,64]",
               "algo.lr_end_factor=0.1", "algo.loss_function=l2", "algo.double_dqn=true", "algo.max_grad_norm=null"]


def _small_cfg(extra=()):
    return compose_config([*SMALL, "env=cartpole", *GENERIC_DQN, "trainer.iterations=120", "trainer.eval_every=60",
                           *extra])


def test_same_seed_same_numbers(tmp_path):
    a = train(_small_cfg(), tmp_path / "a")
    b = train(_small_cfg(), tmp_path / "b")
    rows_a, rows_b = read_metrics(tmp_path / "a" / "metrics.csv"), read_metrics(tmp_path / "b" / "metrics.csv")
    strip = lambda rows: [{k: v for k, v in r.items() if k not in ("wall_time_s", "iterations_per_s")} for r in rows]  # noqa: E731
    assert strip(rows_a) == strip(rows_b)
    assert a["final_return_mean"] == b["final_return_mean"]
    wa = load_checkpoint(tmp_path / "a" / "checkpoints" / "iter_00000120.pt")["agent"]["loss"]
    wb = load_checkpoint(tmp_path / "b" / "checkpoints" / "iter_00000120.pt")["agent"]["loss"]
    assert all(torch.equal(wa[k], wb[k]) for k in wa)
    c = train(_small_cfg(["seed=1"]), tmp_path / "c")
    assert strip(read_metrics(tmp_path / "c" / "metrics.csv")) != strip(rows_a)
    assert c["seed"] == 1


def test_checkpoint_restores_the_policy(tmp_path):
    from rlpipe.algos.dqn import make_agent
    from rlpipe.envs import make_env

    cfg = _small_cfg()
    train(cfg, tmp_path / "run")
    state = load_checkpoint(tmp_path / "run" / "checkpoints" / "iter_00000120.pt")
    env = make_env(cfg.env, train=False, seed=0)
    fresh = make_agent(cfg.algo, env, iterations=1)
    td = env.reset()
    before = fresh.policy(td.clone())["action_value"]
    fresh.load_state_dict(state["agent"])
    after = fresh.policy(td.clone())["action_value"]
    assert not torch.equal(before, after)
    assert int(fresh.schedules[0].steps) == 120  # the exploration schedule resumes where it was


@pytest.mark.slow
def test_dqn_learns_cartpole(tmp_path):
    cfg = compose_config([
        "env=cartpole", "trainer.iterations=6000", "trainer.eval_every=1000", "trainer.final_eval_episodes=20",
        "trainer.compile=false", "trainer.progress_bar=false", "trainer.checkpoint_every=100000",
        "algo.init_random_frames=1000", "algo.batch_size=64", "algo.lr=1e-3", "algo.target_update.period=250",
        "algo.exploration.annealing_steps=2000", "algo.exploration.eps_end=0.05", "algo.q_network.num_cells=[64,64]",
        "algo.q_network.init=torch_default", *GENERIC_DQN[:2], *GENERIC_DQN[3:], "trainer.log_every=200",
    ])
    summary = train(cfg, tmp_path / "run")
    assert summary["random_policy_return"] < 40
    assert summary["final_return_mean"] > 150, summary


def test_multirun_sweep_writes_one_complete_run_dir_per_job(tmp_path):
    small = [a for a in SMALL if not a.startswith("trainer.iterations")]
    proc = run_train(["-m", *small, "trainer.iterations=100", "trainer.checkpoint_every=100", "seed=0,1",
                      f"hydra.sweep.dir={tmp_path}/sweep"], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    summaries = sorted((tmp_path / "sweep").glob("*/summary.json"))
    assert [p.parent.name for p in summaries] == ["0", "1"]
    assert [json.loads(p.read_text())["seed"] for p in summaries] == [0, 1]
    assert all((p.parent / "metrics.csv").exists() and (p.parent / "training_curve.png").exists() for p in summaries)


def test_default_sweep_dir_is_under_outputs():
    cfg_text = (CONF / "config.yaml").read_text()
    assert "dir: outputs/multirun/" in cfg_text and "dir: outputs/${now:" in cfg_text


def test_a_nan_loss_stops_the_run_and_keeps_the_last_good_checkpoint(tmp_path, monkeypatch):
    import rlpipe.trainer as trainer
    from rlpipe.errors import TrainingDiverged

    real = trainer.make_update
    calls = {"n": 0}

    def poisoned(*args, **kwargs):
        update = real(*args, **kwargs)

        def step(batch):
            calls["n"] += 1
            loss, terms = update(batch)
            return (loss * float("nan"), terms) if calls["n"] == 150 else (loss, terms)

        return step

    monkeypatch.setattr(trainer, "make_update", poisoned)
    cfg = compose_config([*SMALL, "trainer.checkpoint_every=100"])
    expected = r"iteration 150: the loss is nan; the last good checkpoint is .*iter_00000100\.pt"
    with pytest.raises(TrainingDiverged, match=expected):
        train(cfg, tmp_path / "run")
    assert [p.name for p in (tmp_path / "run" / "checkpoints").glob("*.pt")] == ["iter_00000100.pt"]
    assert load_checkpoint(tmp_path / "run" / "checkpoints" / "iter_00000100.pt")["iteration"] == 100


def test_defaults_differ_from_the_tutorial_only_where_documented():
    """`algo=dqn env=mountaincar` trains with the tutorial experiment's values; it steps 4 env copies
    once per iteration instead of one env 4 times (the same 4 frames and 1 gradient step per
    iteration) and reports the validated agent (trainer.final_policy, chosen after training)."""
    tutorial = compose_config(["experiment=mountaincar_dqn_tutorial"])
    defaults = compose_config(["algo=dqn", "env=mountaincar"])
    a, b = (flatten(OmegaConf.to_container(c)) for c in (defaults, tutorial))
    assert {k: (a[k], b[k]) for k in a if a[k] != b[k]} == {
        "env.num_envs": (4, 1), "trainer.final_policy": ("validated", "last")}
    for cfg in (defaults, tutorial):
        assert (cfg.algo.frames_per_batch, cfg.algo.updates_per_batch, cfg.trainer.iterations) == (4, 1, 150_000)


def test_final_policy_choice_does_not_change_training(tmp_path):
    """trainer.final_policy picks the reported agent after training: the same seed gives the same
    curve and weights either way, only the reported agent differs."""
    from rlpipe.saved_agents import resolve

    strip = lambda rows: [{k: v for k, v in r.items() if k not in ("wall_time_s", "iterations_per_s")} for r in rows]  # noqa: E731
    runs = {}
    for policy in ("best_eval", "last", "validated"):
        cfg = compose_config([*SMALL, f"trainer.final_policy={policy}", "trainer.validation_candidates=2",
                              "trainer.validation_episodes=4"])
        runs[policy] = train(cfg, tmp_path / policy)
    rows = {p: strip(read_metrics(tmp_path / p / "metrics.csv")) for p in runs}
    assert rows["best_eval"] == rows["last"] == rows["validated"]
    assert runs["best_eval"]["last_policy_return"] == runs["last"]["last_policy_return"] == \
        runs["validated"]["last_policy_return"]
    assert runs["last"]["final_return_mean"] == runs["last"]["last_policy_return"]["mean"]
    assert runs["best_eval"]["final_return_mean"] == runs["best_eval"]["best_eval_policy_return"]["mean"]

    # validated: the 2 best of the 4 periodic evaluations (0, 100, 200, 300) and the last weights,
    # each on the same 4 validation episodes; the best of those is reported on the 100 test episodes.
    v = runs["validated"]
    candidates = v["validation"]
    assert len(candidates) == 3 and candidates[-1]["last"] and candidates[-1]["iteration"] == 300
    evaluations = {int(r["iteration"]): float(r["eval_return_mean"]) for r in read_metrics(tmp_path / "validated" /
                                                                                           "metrics.csv")
                   if r["eval_return_mean"] not in ("", None)}
    assert [c["eval_return_mean"] for c in candidates[:2]] == pytest.approx(sorted(evaluations.values())[::-1][:2])
    chosen = max(candidates, key=lambda c: c["validation_return_mean"])
    assert v["validated_iteration"] == chosen["iteration"]
    assert v["final_return_mean"] == v["validated_policy_return"]["mean"]
    assert "validation" not in runs["best_eval"]
    run_dir, path = resolve(str(tmp_path / "validated"), None, "validated")
    assert load_checkpoint(path)["iteration"] == chosen["iteration"]


def test_runs_started_together_each_get_their_own_directory(tmp_path):
    """`for s in 0 1 2 3; do python src/train.py seed=$s & done`: four runs, four directories, each
    with its own seed in its config and its summary."""
    import subprocess
    import sys

    small = [*SMALL, "trainer.iterations=50", "trainer.eval_every=50", "trainer.checkpoint_every=50"]
    procs = [subprocess.Popen([sys.executable, str(ROOT / "src" / "train.py"), *small, f"seed={s}"], cwd=tmp_path,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for s in range(4)]
    for p in procs:
        assert p.wait(timeout=300) == 0, p.stderr.read()[-2000:]
    runs = sorted(p.parent for p in (tmp_path / "outputs").glob("*/*/summary.json"))
    assert len(runs) == 4
    seeds = sorted(json.loads((r / "summary.json").read_text())["seed"] for r in runs)
    assert seeds == [0, 1, 2, 3]
    for r in runs:
        assert f"seed: {json.loads((r / 'summary.json').read_text())['seed']}\n" in (r / "config.yaml").read_text()


def test_a_new_run_never_writes_into_a_directory_holding_a_run(tmp_path):
    from rlpipe.errors import ConfigError

    cfg = _small_cfg(["trainer.iterations=50", "trainer.eval_every=50"])
    train(cfg, tmp_path / "run")
    before = (tmp_path / "run" / "metrics.csv").read_text()
    with pytest.raises(ConfigError, match="already holds a run: a new run never writes into it"):
        train(cfg, tmp_path / "run")
    assert (tmp_path / "run" / "metrics.csv").read_text() == before


def test_the_run_directory_keeps_the_console_lines_in_train_log(tmp_path):
    run = tmp_path / "run"
    proc = run_train([*SMALL, "trainer.iterations=100", f"hydra.run.dir={run}"], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    log = (run / "train.log").read_text()
    assert "training algo=dqn on MountainCar-v0" in log and "iteration 100: eval return" in log
    assert proc.stdout.strip().splitlines()[-1] in log  # the final result line
    bad = run_train([*SMALL, "algo.lr=-1", f"hydra.run.dir={tmp_path}/bad"], cwd=tmp_path)
    assert bad.returncode == 2
    assert "config error: algo.lr=-1.0 is out of range" in (tmp_path / "bad" / "train.log").read_text()


def test_more_workers_than_this_machine_can_open_files_for_is_one_line(tmp_path):
    proc = run_train([*SMALL, "collector.num_workers=1000000", f"hydra.run.dir={tmp_path}/run"], cwd=tmp_path)
    assert proc.returncode == 2
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("config error: collector.num_workers=1000000 is out of range: it must be at most")


def test_init_from_starts_every_member_from_a_shipped_policy_and_its_target_too(tmp_path):
    """init_from= is a fresh run (its own config, schedules, exploration) whose policy starts from
    trained weights; here the shipped MountainCar DQN on a changed env (a weaker engine)."""
    from rlpipe.members import member_state_dict
    from rlpipe.run_directory import load_checkpoint as load
    from rlpipe.saved_agents import PRETRAINED_DIR
    from rlpipe.trainer import setup

    shipped = load(PRETRAINED_DIR / "dqn_mountaincar" / "policy.pt")["policy"]
    cfg = compose_config([*SMALL, "num_seeds=2", "init_from=dqn_mountaincar", "+env.kwargs.force=0.0009"])
    run = setup(cfg, tmp_path / "run", resume=False, member_seeds=None)
    for k in range(2):
        for key, value in member_state_dict(run.agent.policy, k).items():
            torch.testing.assert_close(value, shipped[key])
    online = run.agent.loss.value_network_params.flatten_keys()
    target = run.agent.loss.target_value_network_params.flatten_keys()
    for key in online.keys():
        torch.testing.assert_close(target[key], online[key])
    assert run.iteration == 0 and run.eval_mean.min() > -200  # the shipped agent reaches the flag at once


@pytest.mark.parametrize("source, message", [
    ("a2c_cartpole", "holds an algo=a2c agent; this run trains algo=dqn"),
    ("dqn_mountaincar", r"does not fit this run's network \(module.0.module.0.weight is \[100, 2\] there, "
                        r"\[64, 4\] here\)"),
    ("no/such/run", "is not a run directory"),
])
def test_init_from_refuses_another_algorithm_or_network_in_one_line(tmp_path, source, message):
    from rlpipe.errors import ConfigError

    cfg = compose_config([*SMALL, "env=cartpole", *GENERIC_DQN, f"init_from={source}"])
    with pytest.raises(ConfigError, match=message):
        train(cfg, tmp_path / "run")


A2C_TINY = ["algo=a2c", "env=cartpole", "env.num_envs=2", "trainer.iterations=40", "trainer.eval_every=10",
            "trainer.log_every=10", "trainer.checkpoint_every=40", "trainer.eval_episodes=2",
            "trainer.final_eval_episodes=2", "trainer.validation_episodes=2", "trainer.compile=false",
            "trainer.progress_bar=false"]


@pytest.mark.parametrize("parts", ["all", "policy"])
def test_init_from_transfers_the_critic_with_the_policy_unless_told_policy_alone(tmp_path, parts):
    """A run's chosen weights carry every network it trained (best_policy.pt's "networks"); init_from
    loads the critic too into every member (from one member of a 2-seed run), or with
    init_from_parts=policy the policy alone, the critic starting fresh."""
    from rlpipe.members import member_state_dict
    from rlpipe.trainer import setup

    train(compose_config([*A2C_TINY, "num_seeds=2"]), tmp_path / "source")
    saved = load_checkpoint(tmp_path / "source" / "seed_1" / "validated_policy.pt")
    critic = {k: v for k, v in saved["networks"].items() if k.startswith("critic_network_params")}
    assert critic and saved["networks"].keys() >= {f"actor_network_params.{k}" for k in saved["policy"]}
    cfg = compose_config([*A2C_TINY, "num_seeds=2", "seed=7", f"init_from={tmp_path / 'source' / 'seed_1'}",
                          f"init_from_parts={parts}"])
    run = setup(cfg, tmp_path / "run", resume=False, member_seeds=None)
    for k in range(2):
        for key, value in member_state_dict(run.agent.policy, k).items():
            torch.testing.assert_close(value, saved["policy"][key])
        here = run.agent.member_networks(k)
        same = [torch.equal(here[key], value) for key, value in critic.items()]
        assert all(same) if parts == "all" else not any(same)


def test_member_networks_are_each_members_own_and_load_back_into_another_member():
    """SAC's Q-ensemble leads with its 2 networks, then the members: a member's networks are shaped as
    the recipe trained alone, and member 1's written into member 0 leave member 1 untouched."""
    from rlpipe.algos import make_agent
    from rlpipe.envs import make_env

    cfg = compose_config(["algo=sac", "env=pendulum"])
    env = make_env(cfg.env, train=True, seed=0)
    build = make_agent
    solo, pair = build(cfg.algo, env, iterations=1), build(cfg.algo, env, iterations=1, seeds=[0, 1])
    first, second = pair.member_networks(0), pair.member_networks(1)
    assert {k: v.squeeze().shape for k, v in first.items()} == {
        k: v.squeeze().shape for k, v in solo.member_networks(0).items()}
    solo.load_member_networks(0, second)  # a member's networks start a one-seed run
    for key, value in solo.member_networks(0).items():
        torch.testing.assert_close(value.squeeze(), second[key].squeeze())
    assert not all(torch.equal(first[k], second[k]) for k in first)
    pair.load_member_networks(0, second)
    for key, value in pair.member_networks(0).items():
        torch.testing.assert_close(value, second[key])
        torch.testing.assert_close(pair.member_networks(1)[key], second[key])
    with pytest.raises(ValueError, match="is \\[2, 1, 256\\] there"):
        solo.load_member_networks(0, {**solo.member_networks(0), next(iter(first)): torch.zeros(2, 1, 256)})
    env.close()


TINY = [o for o in SMALL if not o.startswith("algo.")] + [
    "trainer.iterations=4", "trainer.eval_every=4", "trainer.log_every=1", "trainer.eval_episodes=1",
    "trainer.final_eval_episodes=1", "trainer.validation_episodes=1", "env.max_episode_steps=20"]


@pytest.mark.parametrize(("overrides", "terms"), [
    (["algo=dqn", "algo.init_random_frames=64", "algo.batch_size=16"], []),
    (["algo=a2c", "env=cartpole", "algo.num_steps=4"], ["loss_objective", "loss_critic", "loss_entropy"]),
    (["algo=ppo", "env=cartpole", "algo.num_steps=8", "algo.batch_size=8", "algo.num_epochs=1",
      "algo.entropy_coef=0.01"], ["loss_objective", "loss_entropy", "loss_critic"]),
    (["algo=sac", "env=pendulum", "algo.init_random_frames=16", "algo.batch_size=8", "num_seeds=2"],
     ["loss_actor", "loss_qvalue", "loss_alpha"]),
    # TD3's 4 steps an iteration end on the actor's (SB3's cycle): every row's terms are that step's
    (["algo=td3", "env=pendulum", "algo.init_random_frames=16", "algo.batch_size=8", "num_seeds=2"],
     ["loss_actor", "loss_qvalue"]),
], ids=["dqn", "a2c", "ppo", "sac_k2", "td3_k2"])
def test_metrics_hold_each_loss_term_and_their_sum(tmp_path, overrides, terms):
    """`loss` is the total each member minimised; `loss_<term>` columns hold its parts (CleanRL's
    losses/* charts), every one the loss module returned, and they add up to `loss`."""
    summary = train(compose_config([*TINY, *overrides]), tmp_path / "run")
    for member in sorted((tmp_path / "run").glob("seed_*")) or [tmp_path / "run"]:
        rows = read_metrics(member / "metrics.csv")
        assert [c for c in rows[0] if c.startswith("loss_")] == terms
        trained = [r for r in rows if r["loss"] is not None]
        assert len(trained) == summary["iterations"]
        for r in trained if terms else []:
            assert sum(r[t] for t in terms) == pytest.approx(r["loss"], rel=1e-5, abs=1e-6)


def test_a_torchrl_csv_logger_gets_every_column_and_is_closed(tmp_path):
    """TorchRL's CSVLogger (whose experiment has no `flush`) mirrors the metrics, the loss terms
    included, and the run closes it through the Logger's own `close`."""
    cfg = compose_config([*TINY, "algo=a2c", "env=cartpole", "algo.num_steps=4",
                          "logger.backend={_target_: torchrl.record.loggers.CSVLogger, exp_name: torchrl_csv}"])
    train(cfg, tmp_path / "run")
    scalars = {p.stem for p in (tmp_path / "run" / "torchrl_csv" / "scalars").glob("*.csv")}
    assert {"loss", "loss_objective", "loss_critic", "loss_entropy", "eval_return_mean"} <= scalars
    rows = (tmp_path / "run" / "torchrl_csv" / "scalars" / "loss_critic.csv").read_text().splitlines()
    assert len(rows) == 4  # one per iteration (log_every=1), all written out by the close

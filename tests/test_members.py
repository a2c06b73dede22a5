"""Several seeds in one process (`num_seeds`): members are independent agents, each exactly what its
own network, batch and gradient make it, with a complete run directory of its own."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
import torch
from tensordict import TensorDict
from torch import nn

from conftest import ROOT, SMALL, compose_config
from rlpipe.envs import make_env
from rlpipe.members import member_state_dict, workers_to_member_major
from rlpipe.run_directory import load_checkpoint
from rlpipe.run_outputs import read_metrics
from rlpipe.stacked import StackedLinear
from rlpipe.trainer import train
from rlpipe.update import make_update

A2C_SMALL = [o for o in SMALL if not o.startswith("algo.")] + ["algo=a2c", "env=cartpole", "trainer.iterations=30",
                                                              "trainer.eval_every=10", "trainer.log_every=5",
                                                              "algo.num_steps=8", "env.num_envs=2"]
DROP = ("wall_time_s", "iterations_per_s")


def _rows(path):
    return [{k: v for k, v in r.items() if k not in DROP} for r in read_metrics(path)]


def _agents(overrides, seeds):
    from rlpipe.algos import make_agent

    cfg = compose_config(overrides)
    env = make_env(cfg.env, train=True, seed=0)
    build = make_agent
    torch.manual_seed(0)
    stacked = build(cfg.algo, env, iterations=10, seeds=seeds)
    solo = build(cfg.algo, env, iterations=10)
    return cfg, env, stacked, solo


def _load_member(solo, stacked, k, members):
    """Member k's networks and target networks (every tensor of the loss with a leading member dim)."""
    own = solo.loss.state_dict()

    def member(key, t):
        t = t.movedim(stacked.member_dim(key), 0) if t.dim() else t
        if t.shape[:1] == (members,) and t.shape[1:] in (own[key].shape, (1, *own[key].shape)):
            return t[k].reshape(own[key].shape)
        return t

    solo.loss.load_state_dict({key: member(key, t) for key, t in stacked.loss.state_dict().items()})


def _transitions(n: int, obs: int, actions: int, seed: int) -> TensorDict:
    g = torch.Generator().manual_seed(seed)
    done = torch.rand(n, 1, generator=g) < 0.1
    return TensorDict({
        "observation": torch.randn(n, obs, generator=g), "action": torch.randint(0, actions, (n,), generator=g),
        "next": {"observation": torch.randn(n, obs, generator=g), "reward": torch.randn(n, 1, generator=g),
                 "terminated": done, "done": done.clone(), "truncated": torch.zeros(n, 1, dtype=torch.bool)},
    }, [n])


def _grads(agent):
    return [None if p.grad is None else p.grad.clone() for p in agent.loss.parameters()]  # None: not trained


def _dqn_rows(members, per_member, obs, actions):
    data = _transitions(members * per_member, obs, actions, seed=7)
    data["next", "reward"][per_member:2 * per_member] *= 100  # member 1's gradient is far larger than the others'
    return data


def _a2c_segments(members, per_member, obs, actions):
    n, steps = 2, per_member // 2
    data = _transitions(members * per_member, obs, actions, seed=3).reshape(members * n, steps)  # member-major
    data["next", "reward"][n:2 * n] *= 50
    return data


def _recurrent_segments(members, per_member, obs, actions, hidden=16):
    """A2C segments for a recurrent actor: each segment's stored cell state (both LSTM keys and the
    GRU's), and episode starts inside the segments as well as at their first steps."""
    data = _a2c_segments(members, per_member, obs, max(actions, 1))
    g = torch.Generator().manual_seed(11)
    if not actions:  # continuous (LunarLanderContinuous: 2 dims in [-1, 1])
        data["action"] = torch.rand(*data.shape, 2, generator=g) * 2 - 1
    is_init = torch.rand(*data.shape, 1, generator=g) < 0.15
    is_init[:, 0] = True
    data["is_init"] = is_init
    for key in ("recurrent_state_h", "recurrent_state_c", "recurrent_state"):
        data[key] = torch.randn(*data.shape, 1, hidden, generator=g) * ~is_init.unsqueeze(-1)
    return data


def _ppo_rows(members, per_member, obs, actions):
    """Fresh-batch rows as PPO's minibatches hold them: with the log-probabilities the collector
    sampled with, and GAE's advantages, value targets and values."""
    data = _transitions(members * per_member, obs, actions, seed=5)
    g = torch.Generator().manual_seed(6)
    data["action_log_prob"] = -torch.rand(data.shape[0], generator=g) * 2
    data["advantage"] = torch.randn(data.shape[0], 1, generator=g)
    data["advantage"][per_member:2 * per_member] *= 30
    data["value_target"] = torch.randn(data.shape[0], 1, generator=g)
    data["state_value"] = data["value_target"] + torch.randn(data.shape[0], 1, generator=g)  # value clipping's
    return data


def _ppo_continuous_rows(members, per_member, obs, actions):
    data = _ppo_rows(members, per_member, obs, 2)
    data["action"] = torch.rand(data.shape[0], 1, generator=torch.Generator().manual_seed(4)) * 4 - 2
    return data


def _sac_rows(members, per_member, obs, actions):
    data = _transitions(members * per_member, obs, 2, seed=8)
    data["action"] = torch.rand(data.shape[0], 1, generator=torch.Generator().manual_seed(9)) * 4 - 2
    data["next", "reward"][per_member:2 * per_member] *= 100
    return data


@pytest.fixture
def fixed_noise(monkeypatch):
    """Normal.rsample's noise as a function of its mean (sin(1000 loc)), not of an RNG's position:
    a member and its one-seed agent then draw the same noise for the same rows, though the stacked
    call draws all members' noise at once."""
    monkeypatch.setattr(torch.distributions.Normal, "rsample",
                        lambda self, sample_shape=(): self.loc + torch.sin(1e3 * self.loc) * self.scale)
    monkeypatch.setattr(torch, "randn_like", lambda x: torch.sin(1e3 * x))  # TD3's smoothing noise, of the action


@pytest.mark.parametrize("overrides,make_batch", [
    (["algo=dqn", "env=mountaincar"], _dqn_rows),
    (["algo=dqn", "env=cartpole", "algo.max_grad_norm=0.01"], _dqn_rows),  # clipping binds: per member
    (["algo=dqn", "env=cartpole", "algo.q_network.dueling=true"], _dqn_rows),
    (["algo=dqn", "env=cartpole", "algo.double_dqn=true", "algo.distributional.enabled=true",
      "algo.distributional.v_min=-5", "algo.distributional.v_max=5"], _dqn_rows),
    (["algo=dqn", "env=cartpole", "algo.double_dqn=true", "algo.distributional.enabled=true",
      "algo.q_network.dueling=true"], _dqn_rows),
    (["algo=dqn", "env=cartpole", "algo.q_network.noisy=true"], _dqn_rows),  # each member's own weight noise
    (["algo=a2c", "env=cartpole", "algo.max_grad_norm=0.05", "env.num_envs=2"], _a2c_segments),
    (["algo=a2c", "env=cartpole", "algo.actor.network=lstm", "algo.actor.num_cells=[16,8]", "env.num_envs=2",
      "algo.max_grad_norm=0.05"], _recurrent_segments),
    (["algo=a2c", "env=lunarlander_continuous", "algo.actor.network=gru", "algo.actor.num_cells=[16]",
      "env.num_envs=2"], _recurrent_segments),
    (["algo=ppo", "env=cartpole", "algo.max_grad_norm=0.05", "algo.clip_value=0.2"], _ppo_rows),
    (["algo=ppo", "env=pendulum", "algo.actor.scale=parameter"], _ppo_continuous_rows),
    (["algo=sac", "env=pendulum", "algo.max_grad_norm=0.5", "algo.actor.num_cells=[16]",
      "algo.critic.num_cells=[16]"], _sac_rows),
    # TD3's first step trains the critic alone (SB3's cycle); with no delay, the actor's term too
    (["algo=td3", "env=pendulum", "algo.max_grad_norm=0.5", "algo.actor.num_cells=[16]",
      "algo.critic.num_cells=[16]"], _sac_rows),
    (["algo=td3", "env=pendulum", "algo.policy_delay=1", "algo.actor.num_cells=[16]",
      "algo.critic.num_cells=[16]"], _sac_rows),
])
def test_a_members_update_equals_the_one_network_update_on_its_rows(overrides, make_batch, fixed_noise):
    """Gradient (clipped where configured), loss and Adam step of member k on its rows of one batch
    are those of a one-seed agent with member k's weights on the same rows."""
    members, per_member = 3, 32
    cfg, env, stacked, solo = _agents(overrides, seeds=[0, 1, 2])
    obs = int(env.observation_spec["observation"].shape[-1])
    actions = int(env.action_spec.space.n) if hasattr(env.action_spec.space, "n") else 0
    data = make_batch(members, per_member, obs, actions)
    rows = data.shape[0] // members
    if cfg.algo.name == "sac":  # the members' temperatures apart (they start equal), so sharing one shows
        stacked.loss.log_alpha.data = torch.tensor([[-1.0], [0.0], [0.7]])
    before = {k: v.clone() for k, v in stacked.loss.state_dict().items()}
    # SAC's members take their batches [K, M] (one temperature each); the others flat, member-major.
    layout = (lambda d: d.reshape(members, -1)) if cfg.algo.name == "sac" else (lambda d: d)
    losses, terms = make_update(stacked, compile=False)(layout(data))
    assert losses.shape == (members,)
    stacked_grads, after = _grads(stacked), {k: v.clone() for k, v in stacked.loss.state_dict().items()}
    for k in range(members):
        stacked.loss.load_state_dict(before)
        _load_member(solo, stacked, k, members)
        solo.optimizer.state.clear()  # fresh Adam moments, as the stacked optimizer's first step had
        solo.gradient_steps, solo.loss_terms = 0, {}  # the first step of a policy delay's cycle, as the stacked one's
        loss, solo_terms = make_update(solo, compile=False)(data[k * rows:(k + 1) * rows])
        torch.testing.assert_close(loss, losses[k:k + 1], rtol=1e-5, atol=1e-6)
        assert solo_terms.keys() == terms.keys()
        for term, value in solo_terms.items():  # each loss term's column too
            # equal_nan: a delayed actor's term before its first step (TD3)
            torch.testing.assert_close(value, terms[term][k:k + 1], rtol=1e-5, atol=1e-6, equal_nan=True, msg=term)
        names = [name for name, _ in stacked.loss.named_parameters()]
        for name, g_stacked, g_solo in zip(names, stacked_grads, _grads(solo), strict=True):
            if g_stacked is None or g_solo is None:  # a delayed actor's step: neither trains it
                assert g_stacked is None and g_solo is None, name
                continue
            torch.testing.assert_close(g_stacked.movedim(stacked.member_dim(name), 0)[k].reshape(g_solo.shape),
                                       g_solo, rtol=1e-5, atol=1e-7, msg=name)
        for key, value in solo.loss.state_dict().items():
            member = after[key].movedim(stacked.member_dim(key), 0) if after[key].dim() else after[key]
            if member.shape[:1] == (members,) and member.shape[1:] in (value.shape, (1, *value.shape)):
                # atol 5e-6: Adam's first step, lr * g / (|g| + eps), turns float rounding in a gradient
                # near eps into up to ~1e-6 here (2 of 65,536 weights at CartPole's tuned lr 2.3e-3).
                torch.testing.assert_close(member[k].reshape(value.shape), value, rtol=1e-5, atol=5e-6,
                                           msg=lambda m, key=key: f"{key}: {m}")
            else:  # shared by all members (gamma, clip_epsilon, ...): as the one-seed agent's
                torch.testing.assert_close(after[key], value, msg=key)


def test_members_start_from_their_own_seeds_initial_weights():
    from rlpipe.algos.dqn import make_agent

    cfg = compose_config(["algo=dqn"])
    env = make_env(cfg.env, train=True, seed=0)
    stacked = make_agent(cfg.algo, env, iterations=1, seeds=[4, 9])
    assert any(isinstance(m, StackedLinear) for m in stacked.policy.modules())
    for k, seed in enumerate([4, 9]):
        torch.manual_seed(seed)
        solo = make_agent(cfg.algo, env, iterations=1)
        mine = member_state_dict(stacked.policy, k)
        assert mine.keys() == solo.policy.state_dict().keys()
        assert all(torch.equal(mine[key], v) for key, v in solo.policy.state_dict().items())


_BASE = [o for o in SMALL if not o.startswith("algo.")]
PPO_SMALL = [*_BASE, "algo=ppo", "env=cartpole", "trainer.iterations=12", "trainer.eval_every=4", "trainer.log_every=2",
             "env.num_envs=2", "algo.num_steps=16", "algo.batch_size=8", "algo.num_epochs=2"]
SAC_SMALL = [*_BASE, "algo=sac", "env=pendulum", "trainer.iterations=40", "trainer.eval_every=10",
             "trainer.log_every=5", "algo.init_random_frames=40", "algo.batch_size=16", "algo.buffer_size=1000",
             "algo.actor.num_cells=[16]", "algo.critic.num_cells=[16]"]
TD3_SMALL = [*[o for o in SAC_SMALL if o != "algo=sac"], "algo=td3"]


@pytest.mark.parametrize("overrides",
                         [SMALL, A2C_SMALL, [*A2C_SMALL, "algo.actor.network=lstm", "algo.actor.num_cells=[16,8]",
                           "env.max_episode_steps=50"],  # short episodes: the recurrent cell steps slowly
                          PPO_SMALL, SAC_SMALL, [*SAC_SMALL, "algo.ou_noise.enabled=true"], TD3_SMALL],
                         ids=["dqn", "a2c", "a2c_lstm", "ppo", "sac", "sac_ou_noise", "td3"])
def test_changing_one_members_seed_leaves_the_others_rows_unchanged(tmp_path, overrides):
    cfg = compose_config(overrides)
    train(cfg, tmp_path / "a", member_seeds=[0, 1, 2])
    train(cfg, tmp_path / "b", member_seeds=[0, 5, 2])
    for seed in (0, 2):
        a = _rows(tmp_path / "a" / f"seed_{seed}" / "metrics.csv")
        assert a == _rows(tmp_path / "b" / f"seed_{seed}" / "metrics.csv") and len(a) > 3
    assert _rows(tmp_path / "a" / "seed_1" / "metrics.csv") != _rows(tmp_path / "b" / "seed_5" / "metrics.csv")
    # Not one agent logged three times: the members learn different things.
    losses = [[r["loss"] for r in _rows(tmp_path / "a" / f"seed_{s}" / "metrics.csv")][1:] for s in (0, 1, 2)]
    assert losses[0] != losses[1] != losses[2]


def test_a_several_seed_run_leaves_a_complete_run_dir_per_member(tmp_path):
    run = tmp_path / "run"
    proc = subprocess.run([sys.executable, str(ROOT / "src" / "train.py"), *SMALL, "num_seeds=3", "seed=10",
                           f"hydra.run.dir={run}"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "3 members (seeds 10..12)" in proc.stdout
    overall = json.loads((run / "run_summary.json").read_text())
    assert overall["seeds"] == [10, 11, 12] and set(overall["members"]) == {"10", "11", "12"}
    for seed in (10, 11, 12):
        member = run / f"seed_{seed}"
        for name in ("config.yaml", "metrics.csv", "training_curve.png", "best_policy.pt", "summary.json"):
            assert (member / name).is_file(), (seed, name)
        summary = json.loads((member / "summary.json").read_text())
        assert summary["seed"] == seed and summary["frames"] == 200 + 300 * 4
        assert f"seed: {seed}" in (member / "config.yaml").read_text()
        assert "num_seeds: 1" in (member / "config.yaml").read_text()
        rows = read_metrics(member / "metrics.csv")
        assert rows[-1]["iteration"] == 300 and rows[-1]["frames"] == 200 + 300 * 4
        best = load_checkpoint(member / "best_policy.pt")
        assert best["iteration"] == summary["best_eval_iteration"]
    # Tools work on a member and on the whole run.
    ev = subprocess.run([sys.executable, str(ROOT / "src" / "evaluate.py"), f"run={run}/seed_11", "checkpoint=best",
                         "episodes=3"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert ev.returncode == 0, ev.stderr
    # checkpoint=latest: the member's slice of the run's shared checkpoint, its last weights, on the
    # final evaluation's episodes (seeds s + 2 by default) gives the summary's last-policy return
    ev = subprocess.run([sys.executable, str(ROOT / "src" / "evaluate.py"), f"run={run}/seed_11", "episodes=3"],
                        cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert ev.returncode == 0, ev.stderr
    latest = json.loads((run / "seed_11" / "eval_trained_iter_00000300.json").read_text())
    assert latest["checkpoint"] == "../checkpoints/iter_00000300.pt" and latest["checkpoint_iteration"] == 300
    last = json.loads((run / "seed_11" / "summary.json").read_text())["last_policy_return"]
    assert (latest["mean"], latest["min"], latest["max"]) == (last["mean"], last["min"], last["max"])
    report = subprocess.run([sys.executable, str(ROOT / "src" / "report.py"), str(run)], cwd=tmp_path,
                            capture_output=True, text=True, timeout=300)
    assert report.returncode == 0, report.stderr
    assert "| 3 |" in (run / "report" / "report.md").read_text() and (run / "report" / "curves.png").is_file()
    plot = subprocess.run([sys.executable, str(ROOT / "src" / "plot.py"), f"run={run}"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert plot.returncode == 0 and (run / "training_curves.png").is_file(), plot.stderr


@pytest.mark.parametrize("base", [
    [*SMALL, "num_seeds=2", "trainer.iterations=160", "trainer.checkpoint_every=40", "trainer.eval_every=40",
     "trainer.log_every=20"],
    [*A2C_SMALL, "algo.actor.network=gru", "algo.actor.num_cells=[16,8]", "env.max_episode_steps=50", "num_seeds=2",
     "trainer.iterations=24", "trainer.checkpoint_every=8", "trainer.eval_every=8", "trainer.log_every=4"],
], ids=["dqn", "a2c_gru"])
def test_a_several_seed_run_resumes_exactly(tmp_path, base):
    cfg = compose_config(base)
    train(cfg, tmp_path / "whole")
    train(cfg, tmp_path / "cut")
    for later in sorted((tmp_path / "cut" / "checkpoints").glob("iter_*.pt"))[1:]:
        later.unlink()
    resumed = train(cfg, tmp_path / "cut", resume=True)
    assert resumed["seeds"] == [0, 1]
    for seed in (0, 1):
        assert _rows(tmp_path / "whole" / f"seed_{seed}" / "metrics.csv") == \
            _rows(tmp_path / "cut" / f"seed_{seed}" / "metrics.csv")


def test_a_worker_batch_is_regrouped_by_member():
    """[worker, member * copy, time] -> member-major [member * worker * copy, time]."""
    workers, members, copies, steps = 2, 3, 2, 4
    w, k, n, t = torch.meshgrid(*(torch.arange(x) for x in (workers, members, copies, steps)), indexing="ij")
    code = (1000 * k + 100 * w + 10 * n + t).reshape(workers, members * copies, steps)
    out = workers_to_member_major(TensorDict({"code": code}, [workers, members * copies, steps]), members)
    assert out.shape == (members * workers * copies, steps)
    expected = [[1000 * kk + 100 * ww + 10 * nn + tt for tt in range(steps)]
                for kk in range(members) for ww in range(workers) for nn in range(copies)]
    assert out["code"].tolist() == expected


@pytest.mark.parametrize("overrides", [[*SMALL, "trainer.iterations=60"], [*A2C_SMALL, "trainer.iterations=12"],
                                       [*TD3_SMALL, "trainer.iterations=20"]], ids=["dqn", "a2c", "td3"])
def test_several_seeds_with_worker_processes(tmp_path, overrides):
    summary = train(compose_config([*overrides, "num_seeds=2", "collector.num_workers=2", "trainer.eval_every=6",
                                    "trainer.log_every=6"]), tmp_path / "run")
    member = json.loads((tmp_path / "run" / "seed_1" / "summary.json").read_text())
    cfg = compose_config(overrides)
    per_batch = 2 * cfg.env.num_envs * (cfg.algo.num_steps if "num_steps" in cfg.algo else 1)
    warmup = 0 if "num_steps" in cfg.algo else -(-cfg.algo.init_random_frames // per_batch) * per_batch
    assert member["frames"] == warmup + cfg.trainer.iterations * per_batch and summary["seeds"] == [0, 1]


def test_several_seeds_refuse_what_they_cannot_do_in_one_line(tmp_path):
    from rlpipe.errors import ConfigError

    with pytest.raises(ConfigError, match="num_seeds=0"):
        train(compose_config([*SMALL, "num_seeds=0"]), tmp_path / "c")


def test_first_layer_l2_decays_the_stacked_first_layer():
    from rlpipe.policies import first_layer_l2

    _, _, stacked, _ = _agents(["algo=a2c", "env=cartpole", "algo.actor.l2=0.01"], seeds=[0, 1])
    actor = stacked.policy
    decayed, rest = first_layer_l2(actor, 0.01)
    first = next(m for m in actor.modules() if isinstance(m, StackedLinear))
    assert decayed["params"] == [first.weight] and decayed["weight_decay"] == 0.02
    assert all(p is not first.weight for p in rest["params"])
    assert len(rest["params"]) == len(list(actor.parameters())) - 1


def test_first_layer_l2_decays_the_stacked_recurrent_input_weights():
    from rlpipe.policies import first_layer_l2
    from rlpipe.stacked import StackedRNNParameters

    _, _, stacked, _ = _agents(["algo=a2c", "env=cartpole", "algo.actor.network=lstm", "algo.actor.l2=0.01"],
                               seeds=[0, 1])
    decayed, rest = first_layer_l2(stacked.policy, 0.01)
    cell = next(m for m in stacked.policy.modules() if isinstance(m, StackedRNNParameters))
    assert decayed["params"] == [cell.weight_ih_l0] and cell.weight_ih_l0.shape[0] == 2
    assert len(rest["params"]) == len(list(stacked.policy.parameters())) - 1


@pytest.mark.parametrize("kind", ["gru", "lstm"])
def test_members_rnn_step_computes_each_members_own_torch_rnn(kind):
    """The stacked cells' batched steps: member k's rows, several steps and two layers, give what
    member k's own `nn.GRU`/`nn.LSTM` gives."""
    from rlpipe.stacked import MembersRNNStep, StackedRNNParameters

    members, rows, steps = 3, 4, 5
    torch.manual_seed(0)
    rnns = [getattr(nn, kind.upper())(6, 8, num_layers=2, batch_first=True) for _ in range(members)]
    weights = StackedRNNParameters()
    for name, _ in rnns[0].named_parameters():
        setattr(weights, name, nn.Parameter(torch.stack([getattr(r, name).detach() for r in rnns])))
    step = MembersRNNStep(weights, kind, num_layers=2)
    x = torch.randn(members * rows, steps, 6)
    h = torch.randn(2, members * rows, 8)
    hx = (h, torch.randn_like(h)) if kind == "lstm" else h
    y, out = step(x, hx)
    for k, rnn in enumerate(rnns):
        mine = slice(k * rows, (k + 1) * rows)
        own_hx = (hx[0][:, mine], hx[1][:, mine]) if kind == "lstm" else hx[:, mine]
        own_y, own_out = rnn(x[mine], own_hx)
        torch.testing.assert_close(y[mine], own_y, rtol=1e-5, atol=1e-6)
        for a, b in zip(out if kind == "lstm" else (out,), own_out if kind == "lstm" else (own_out,), strict=True):
            torch.testing.assert_close(a[:, mine], b, rtol=1e-5, atol=1e-6)


def test_a_member_evaluates_from_its_slice_of_the_runs_latest_checkpoint(tmp_path):
    """`evaluate.py run=<run>/seed_<s>` with the default checkpoint=latest: the member's own last
    weights, taken from the checkpoint all members share, give the summary's last-policy return on
    the same episodes (the final evaluation's, seeds s + 2)."""
    sys.path.insert(0, str(ROOT / "src"))
    from omegaconf import OmegaConf

    from evaluate import evaluate
    from rlpipe.trainer import train

    cfg = compose_config([*A2C_SMALL, "num_seeds=2", "seed=5", "trainer.iterations=40", "trainer.eval_every=20",
                          "trainer.checkpoint_every=20", "trainer.final_eval_episodes=4"])
    train(cfg, tmp_path / "run")
    for seed in (5, 6):
        report = evaluate(OmegaConf.create({"run": str(tmp_path / "run" / f"seed_{seed}"), "pretrained": None,
                                            "checkpoint": "latest", "policy": "trained", "episodes": 4, "seed": None,
                                            "video": False, "video_episodes": 1, "out": str(tmp_path / "eval")}))
        last = json.loads((tmp_path / "run" / f"seed_{seed}" / "summary.json").read_text())["last_policy_return"]
        assert report["checkpoint_iteration"] == 40
        assert (report["mean"], report["min"], report["max"]) == (last["mean"], last["min"], last["max"])


def test_the_compiled_tanh_is_xlas_rational_within_its_error_and_the_eager_one_is_torchs():
    """rlpipe.networks.Tanh: eagerly `torch.tanh` exactly; compiled, XLA's rational approximation,
    within 3.2e-7 of float64 tanh over [-12, 12] (saturating to +-1 beyond the clamp), with tanh's
    own gradient 1 - y^2 of its output."""
    from rlpipe.networks import Tanh

    x = torch.linspace(-12, 12, 20001, dtype=torch.float32)
    assert torch.equal(Tanh()(x), torch.tanh(x))
    compiled = torch.compile(Tanh())
    xg = x.clone().requires_grad_(True)
    y = compiled(xg)
    assert not torch.equal(y.detach(), torch.tanh(x))  # the rational, not torch's tanh
    assert (y.detach().double() - torch.tanh(x.double())).abs().max().item() <= 3.2e-7
    assert y.detach().abs().max().item() <= 1.0
    y.backward(torch.ones_like(y))
    torch.testing.assert_close(xg.grad, 1 - y.detach() ** 2, rtol=0, atol=2e-7)  # up to a fused multiply-add

"""Atari (ALE v5 through ale-py): the preprocessing protocol, stacked CNN members, PPO with a shared
encoder, one-line errors."""

from __future__ import annotations

import re
import subprocess
import sys

import cv2
import gymnasium as gym
import numpy as np
import pytest
import torch

from conftest import ROOT, compose_config, run_train
from rlpipe.envs import atari, make_env
from rlpipe.errors import ConfigError


def _cfg(*overrides: str):
    return compose_config(["algo=ppo", "env=atari", *overrides])


def _raw(game: str, seed: int):
    """The bare ALE env the pipeline's is made from: one frame per step, no sticky actions."""
    env = gym.make(atari.env_id(game), frameskip=1, repeat_action_probability=0.0, obs_type="grayscale")
    env.reset(seed=seed)
    return env


def test_an_agent_step_is_four_frames_with_the_last_two_max_pooled_then_resized():
    cfg = _cfg("env.game=Breakout", "env.atari.noop_max=0", "env.atari.fire_reset=false")
    env = atari.make_gym_env(cfg.env)
    raw = _raw("Breakout", seed=3)
    env.reset(seed=3)
    for action in [1, 2, 3, 2, 0, 3]:  # FIRE launches the ball: the frames move
        obs, *_ = env.step(action)
        frames = [raw.step(action)[0] for _ in range(4)]
        expected = cv2.resize(np.maximum(frames[2], frames[3]), (84, 84), interpolation=cv2.INTER_AREA)
        assert obs.shape == (84, 84) and obs.dtype == np.uint8
        np.testing.assert_array_equal(obs, expected)
    assert env.unwrapped.ale.getEpisodeFrameNumber() == 6 * 4


def test_a_reset_plays_1_to_30_noop_frames_drawn_from_the_env_seed():
    cfg = _cfg("env.atari.fire_reset=false")
    counts = []
    for seed in range(8):
        env = atari.make_gym_env(cfg.env)
        env.reset(seed=seed)
        counts.append(env.unwrapped.ale.getEpisodeFrameNumber())
        again = atari.make_gym_env(cfg.env)
        again.reset(seed=seed)
        assert again.unwrapped.ale.getEpisodeFrameNumber() == counts[-1]
    assert all(1 <= n <= 30 for n in counts) and len(set(counts)) > 1


def test_fire_reset_presses_fire_after_a_reset_and_after_each_lost_life_and_keeps_the_score():
    cfg = _cfg("env.game=Breakout", "env.atari.noop_max=0")
    env = atari.make_gym_env(cfg.env)
    env.reset(seed=0)
    assert env.unwrapped.ale.getEpisodeFrameNumber() == 2 * 4  # FIRE, then action 2: two agent steps
    lives, fired = env.unwrapped.ale.lives(), 0
    for _ in range(2000):
        before = env.unwrapped.ale.getEpisodeFrameNumber()
        _, _, terminated, truncated, _ = env.step(0)  # NOOP: the ball is lost, a life at a time
        if env.unwrapped.ale.lives() < lives and not terminated:
            assert env.unwrapped.ale.getEpisodeFrameNumber() - before == 3 * 4  # the step and the two presses
            fired += 1
        lives = env.unwrapped.ale.lives()
        if terminated or truncated:
            break
    assert fired == 4 and terminated  # Breakout's 5 lives: 4 relaunches, then the game ends
    freeway = atari.make_gym_env(_cfg("env.game=Freeway", "env.atari.noop_max=0").env)  # no FIRE action
    freeway.reset(seed=0)
    assert freeway.unwrapped.ale.getEpisodeFrameNumber() == 0


def test_observations_stack_the_newest_four_frames_as_uint8():
    env = make_env(_cfg().env, train=True, seed=0, num_envs=2)
    td = env.rollout(40, break_when_any_done=False)
    obs, nxt = td["observation"], td["next", "observation"]
    assert obs.shape == (2, 40, 4, 84, 84) and obs.dtype == torch.uint8
    assert torch.equal(nxt[:, :, :3], obs[:, :, 1:])  # each step drops the oldest frame, adds one
    assert torch.equal(obs[:, 1:], nxt[:, :-1])
    assert not torch.equal(nxt[:, -1, 3], nxt[:, -2, 3])


def _fixed_actions(env, steps: int, seed: int):
    g = torch.Generator().manual_seed(seed)
    td = env.reset()
    out = []
    for _ in range(steps):
        td["action"] = torch.randint(0, int(env.action_spec.n if hasattr(env.action_spec, "n") else
                                            env.action_spec.space.n), td["done"].shape[:-1], generator=g)
        result, td = env.step_and_maybe_reset(td)
        out.append(result["next"].clone())
    return torch.stack(out, -1)


def test_training_clips_rewards_and_marks_lost_lives_and_evaluation_keeps_the_true_score():
    cfg = _cfg("env.game=SpaceInvaders")
    train = _fixed_actions(make_env(cfg.env, train=True, seed=5, num_envs=1), 600, seed=1)
    evaluation = _fixed_actions(make_env(cfg.env, train=False, seed=5, num_envs=1), 600, seed=1)
    assert evaluation["reward"].max() > 1 and train["reward"].abs().max() == 1  # SpaceInvaders pays 5-30 an alien
    assert torch.equal(train["reward"], evaluation["reward"].clamp(-1, 1))  # the same game, step for step
    done = train["done"].reshape(-1)
    lost = train["end-of-life"].reshape(-1) & ~done
    assert lost.any() and "end-of-life" not in evaluation.keys()
    lives = train["lives"].reshape(-1)
    assert torch.equal(lost[1:], (lives[1:] < lives[:-1]) & ~done[1:])  # a life lost, the game still on
    assert torch.equal(train["end-of-life"].reshape(-1)[done], done[done])  # the game's end ends it too


def test_a_lost_life_ends_the_value_targets_episode_while_the_game_goes_on():
    """PPO's GAE reads `end-of-life` as the episode's end: no bootstrap at a lost life."""
    from rlpipe.trainer import build_agent

    cfg = _cfg("env.game=Breakout", "env.num_envs=1", "algo.num_steps=8", "algo.batch_size=8")
    agent = build_agent(cfg, make_env(cfg.env, train=True, seed=0), [0], 1, None)
    env = make_env(cfg.env, train=True, seed=0)
    with torch.no_grad():
        batch = env.rollout(600, agent.collect_policy, break_when_any_done=False)
        batch = agent.advantage(batch.unsqueeze(0))
    lost = batch["next", "end-of-life"].squeeze(-1) & ~batch["next", "done"].squeeze(-1)
    assert lost.any()
    reward = batch["next", "reward"].squeeze(-1)
    target = batch["value_target"].squeeze(-1)
    torch.testing.assert_close(target[lost], reward[lost])  # the return stops there
    later = ~lost & ~batch["next", "done"].squeeze(-1)
    assert not torch.allclose(target[later], reward[later])


def test_the_time_limit_bootstraps_while_a_lost_life_and_a_game_over_do_not():
    """TorchRL's EndOfLifeTransform folds `done`, time limits included, into `end-of-life`, and its
    register_keys reads that as `terminated` too; here a truncated game's last value is bootstrapped."""
    from rlpipe.trainer import build_agent

    cfg = _cfg("env.game=Breakout", "env.num_envs=1", "algo.num_steps=8", "algo.batch_size=8",
               "env.max_episode_steps=60")
    agent = build_agent(cfg, make_env(cfg.env, train=True, seed=0), [0], 1, None)
    assert agent.episode_end_readers[0].tensor_keys.terminated == "end-of-life-terminated"
    env = make_env(cfg.env, train=True, seed=0)
    with torch.no_grad():
        batch = env.rollout(600, agent.collect_policy, break_when_any_done=False)
        batch = agent.advantage(batch.unsqueeze(0)).squeeze(0)
    nxt = batch["next"]
    flag = {k: nxt[k].squeeze(-1) for k in ("done", "terminated", "truncated", "end-of-life", "end-of-life-terminated")}
    lives = nxt["lives"].reshape(-1)
    lost = torch.cat([batch["lives"].reshape(-1)[:1] > lives[:1], lives[:-1] > lives[1:]])
    lost &= ~torch.cat([torch.tensor([False]), flag["done"][:-1]])  # not a new game's first lives count
    cut = flag["truncated"] & ~lost
    assert cut.sum() >= 5 and lost.any()  # 60 agent steps a game: truncations and lives lost
    assert torch.equal(flag["end-of-life-terminated"], lost | flag["terminated"])
    assert torch.equal(flag["end-of-life"], lost | flag["done"])
    reward, target = nxt["reward"].squeeze(-1), batch["value_target"].squeeze(-1)
    ends = flag["end-of-life-terminated"]
    torch.testing.assert_close(target[ends], reward[ends])  # no bootstrap at a lost life
    gamma = cfg.algo.gamma
    torch.testing.assert_close(target[cut], reward[cut] + gamma * nxt["state_value"].squeeze(-1)[cut])


@pytest.mark.parametrize("limit", [27000, 20], ids=["no_reset", "truncated"])
def test_collected_values_shifted_are_the_critics_next_state_values(limit):
    """PPO with a shared encoder takes V(s_t+1) from the collected V(s_t), shifted: the critic's own
    values of the next observations. With time-limit ends in the batch (20 agent steps), where a
    shift would read the reset observation's value, every next value is computed instead."""
    from rlpipe.algos import make_agent
    from rlpipe.policies import state_value_fn

    cfg = _cfg("num_seeds=2", "env.num_envs=2", "algo.num_steps=48", "algo.batch_size=48",
               f"env.max_episode_steps={limit}")
    env = make_env(cfg.env, train=True, seed=[0, 1], num_envs=2)
    agent = make_agent(cfg.algo, make_env(cfg.env, train=True, seed=0, num_envs=2), iterations=1, seeds=[0, 1])
    with torch.no_grad():
        batch = env.rollout(48, agent.collect_policy, break_when_any_done=False)
        assert bool(batch["next", "truncated"].any()) == (limit == 20)
        expected = state_value_fn(agent.policy, agent.loss.critic_network)(batch["next", "observation"])
        agent.advantage(batch)
    torch.testing.assert_close(batch["next", "state_value"], expected, rtol=1e-5, atol=1e-5)


def test_stacked_cnn_members_compute_each_members_own_network():
    from rlpipe.members import build_members, member_state_dict
    from rlpipe.networks import NatureCNN
    from rlpipe.stacked import StackedNatureCNN

    frames = torch.randint(0, 256, (3 * 5, 4, 84, 84), dtype=torch.uint8)
    stacked = build_members(NatureCNN, [10, 11, 12])
    for mode in ("loop", "grouped"):
        StackedNatureCNN.mode = mode
        out = stacked(frames).reshape(3, 5, -1)
        for k, seed in enumerate([10, 11, 12]):
            torch.manual_seed(seed)
            solo = NatureCNN()
            torch.testing.assert_close(out[k], solo(frames.reshape(3, 5, 4, 84, 84)[k]), rtol=1e-5, atol=1e-5)
            solo.load_state_dict(member_state_dict(stacked, k))  # the member's slices are the solo network's
    StackedNatureCNN.mode = "loop"


def test_pixels_without_an_image_encoder_is_one_line():
    from rlpipe.algos import make_agent

    cfg = _cfg("algo.encoder=null", "env.num_envs=2", "algo.batch_size=32")
    with pytest.raises(ConfigError, match=r"need an image encoder: algo.encoder=nature_cnn"):
        make_agent(cfg.algo, make_env(cfg.env, train=True, seed=0), iterations=1)


def test_an_unknown_game_is_one_line_with_how_to_list_the_games(tmp_path):
    proc = run_train(["algo=ppo", "env=atari", "env.game=Pongg", f"hydra.run.dir={tmp_path}/run"], cwd=tmp_path)
    assert proc.returncode != 0
    assert proc.stderr.strip().splitlines() == ["config error: env.game='Pongg' is not an ALE game (did you mean "
                                                "Pong?); list them with: python -m rlpipe.atari"]
    listed = subprocess.run([sys.executable, "-m", "rlpipe.atari"], capture_output=True, text=True, check=True).stdout
    assert {"Pong", "Breakout", "SpaceInvaders"} <= set(listed.split())


def test_a_missing_rom_and_a_missing_ale_py_are_one_line(monkeypatch):
    import ale_py.roms

    monkeypatch.setattr(ale_py.roms, "get_rom_path", lambda rom: None)
    with pytest.raises(ConfigError, match=r"env.game='Pong': ale-py \S+ has no ROM for it \(ale_py/roms/pong.bin"):
        atari.env_id("Pong")
    monkeypatch.setitem(sys.modules, "ale_py", None)
    with pytest.raises(ConfigError, match=r"env=atari needs ale-py: pip install 'gymnasium\[atari\]==1.4.0'"):
        atari.env_id("Pong")


@pytest.mark.slow
def test_ppo_trains_two_cnn_members_and_a_killed_run_resumes(tmp_path):
    """Two members with stacked CNNs train and checkpoint; killed, the run resumes to its end (ALE
    states are not saved: the resumed copies start new games, and the run says so)."""
    import json
    import os
    import time

    run = tmp_path / "run"
    args = ["algo=ppo", "env=atari", "num_seeds=2", "env.num_envs=2", "algo.num_steps=16", "algo.batch_size=16",
            "algo.num_epochs=1", "trainer.compile=false", "trainer.iterations=6", "trainer.eval_every=3",
            "trainer.eval_episodes=1", "trainer.final_eval_episodes=1", "trainer.checkpoint_every=1",
            "trainer.log_every=1", "trainer.progress_bar=false", f"hydra.run.dir={run}"]
    proc = subprocess.Popen([sys.executable, str(ROOT / "src" / "train.py"), *args], cwd=tmp_path, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env=dict(os.environ, PYTHONWARNINGS="ignore"))
    deadline = time.time() + 300
    while not list((run / "checkpoints").glob("iter_*.pt")):
        assert proc.poll() is None, proc.communicate()[1][-2000:]
        assert time.time() < deadline, "no checkpoint written"
        time.sleep(0.2)
    proc.kill()
    proc.communicate()
    assert not list(run.glob("**/summary.json"))
    resumed = run_train([f"resume={run}"], cwd=tmp_path, timeout=600)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert "start new episodes" in resumed.stderr
    summaries = [json.loads(p.read_text()) for p in sorted(run.glob("seed_*/summary.json"))]
    assert [s["seed"] for s in summaries] == [0, 1]
    assert all(s["frames"] == 6 * 2 * 16 and s["env"] == "ALE/Pong-v5" for s in summaries)  # agent steps
    assert summaries[0]["final_human_normalised"] == pytest.approx((summaries[0]["final_return_mean"] + 20.7) / 35.3)
    evaluated = subprocess.run([sys.executable, str(ROOT / "src" / "evaluate.py"), f"run={run}/seed_1", "episodes=2",
                                "sticky_actions=true"], capture_output=True, text=True, timeout=600)
    assert evaluated.returncode == 0, evaluated.stderr[-2000:]
    report = json.loads((run / "seed_1" / "eval_trained_iter_00000006.json").read_text())
    assert report["sticky_actions"] and report["frames"] == [4 * n for n in report["lengths"]]
    assert report["human_normalised"] == pytest.approx((report["mean"] + 20.7) / 35.3)


def test_human_normalised_scores_use_mnih_et_al_references():
    assert atari.human_normalised("Pong", 14.6) == pytest.approx(1.0)
    assert atari.human_normalised("Breakout", 1.7) == 0.0
    assert atari.human_normalised("Pitfall", 0.0) is None  # no reference listed


def test_dqn_on_pixels_the_nature_cnn_under_each_family_head_and_members_stacked():
    from rlpipe.algos import make_agent

    for heads in ([], ["algo.q_network.dueling=true"], ["algo.distributional.enabled=true"],
                  ["algo.q_network.noisy=true"]):
        cfg = compose_config(["algo=dqn", "env=atari", "algo.buffer_size=1000", "algo.batch_size=8", *heads])
        env = make_env(cfg.env, train=True, seed=[0, 1])
        agent = make_agent(cfg.algo, env, iterations=1, seeds=[0, 1])
        td = agent.collect_policy(env.reset())
        assert td["action"].shape == (2,) and list(agent.loss.value_network_params.keys(True, True))
        names = [n for n, _ in agent.loss.named_parameters()]
        assert any("encoder.convs.0" in n for n in names), names  # the CNN is the Q-network's, trained with it


def test_dqn_on_pixels_refuses_the_replays_it_does_not_have():
    from rlpipe.algos import make_agent

    for option in ("algo.n_steps=3", "algo.prioritized_replay.enabled=true"):
        cfg = compose_config(["algo=dqn", "env=atari", "algo.buffer_size=1000", option])
        with pytest.raises(ConfigError, match="frame replay .* draws uniform one-step transitions"):
            make_agent(cfg.algo, make_env(cfg.env, train=True, seed=0), iterations=1)
    cfg = compose_config(["algo=dqn", "env=atari", "algo.q_network.encoder=null", "algo.buffer_size=1000"])
    with pytest.raises(ConfigError, match=r"need an image encoder: algo.q_network.encoder=nature_cnn"):
        make_agent(cfg.algo, make_env(cfg.env, train=True, seed=0), iterations=1)


def test_a_replay_buffer_too_big_for_memory_is_one_line_before_anything_runs(tmp_path):
    # 2 members of 40M transitions (527 GiB), not 64 of the default 1M: 64 members' envs take minutes to build
    proc = run_train(["algo=dqn", "env=atari", "num_seeds=2", "algo.buffer_size=40000000",
                      f"hydra.run.dir={tmp_path}/run"], cwd=tmp_path)
    assert proc.returncode != 0
    line = proc.stderr.strip().splitlines()[-1]
    assert re.fullmatch(r"config error: algo.buffer_size=40000000 with 2 member\(s\) needs 5\d\d.\d GiB of frame "
                        r"replay \(7\d{3} bytes a transition\) and this machine has \d+.\d GiB available: lower "
                        r"algo.buffer_size or num_seeds", line), line


@pytest.mark.slow
def test_dqn_trains_two_members_saves_its_frame_replay_apart_and_resumes(tmp_path):
    """The replay goes to its own checkpoint file, only the newest kept; a resume from it reloads it,
    and one from an older checkpoint (whose replay is gone) says so and refills it with random steps."""
    import json

    run = tmp_path / "run"
    args = ["algo=dqn", "env=atari", "num_seeds=2", "env.max_episode_steps=150", "algo.buffer_size=1000",
            "algo.init_random_frames=100", "trainer.iterations=90", "trainer.checkpoint_every=30",
            "trainer.eval_every=90", "trainer.eval_episodes=1", "trainer.final_eval_episodes=1",
            "trainer.log_every=10", "trainer.progress_bar=false", f"hydra.run.dir={run}"]
    proc = run_train(args, cwd=tmp_path, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    ckpts = run / "checkpoints"
    assert sorted(p.name for p in ckpts.glob("replay_*.pt")) == ["replay_00000090.pt"]
    state = torch.load(ckpts / "iter_00000090.pt", weights_only=True)
    assert state["agent"]["replay_buffer"] is None and state["replay_file"] == "replay_00000090.pt"
    replay = torch.load(ckpts / "replay_00000090.pt", weights_only=True)
    # 2 members x 1 copy, every agent step's frame once (and a row per episode end)
    assert len(replay["frames"]) == 2 and replay["frames"][0].dtype == torch.uint8  # a list of the copies' rows
    assert (replay["count"] >= 100 + 90 * 4).all()

    (ckpts / "iter_00000090.pt").unlink()  # as if killed after iteration 60's checkpoint, whose replay is gone
    for summary in run.glob("seed_*/summary.json"):
        summary.unlink()
    resumed = run_train([f"resume={run}"], cwd=tmp_path, timeout=600)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert "the replay buffer of iteration 60 is not kept" in resumed.stderr
    summaries = [json.loads(p.read_text()) for p in sorted(run.glob("seed_*/summary.json"))]
    assert all(s["frames"] == 100 + 90 * 4 + 100 for s in summaries), summaries  # the refill counts as frames
    replay = torch.load(ckpts / "replay_00000090.pt", weights_only=True)
    assert (replay["count"] > 0).all()
    again = run_train([f"resume={run}"], cwd=tmp_path, timeout=600)  # the newest checkpoint's replay: reloaded
    assert again.returncode == 0 and "not kept" not in again.stderr, again.stderr[-2000:]


def test_curves_against_frames_count_agent_steps_for_atari():
    """A trainer frame is one env step: for Atari an agent step of 4 emulator frames, which the plot's
    axis says (CleanRL's `total_timesteps` counts agent steps; papers count emulator frames)."""
    from rlpipe.run_outputs import x_label

    assert x_label("frames", _cfg().env) == "Agent steps (4 Atari frames each)"
    assert x_label("frames", _cfg("env.atari.frame_skip=2").env) == "Agent steps (2 Atari frames each)"
    assert x_label("frames", compose_config(["algo=ppo", "env=cartpole"]).env) == "Frames"
    assert x_label("iteration", _cfg().env) == "Iterations"

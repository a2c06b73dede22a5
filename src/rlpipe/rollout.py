"""`collector=rollout`: the on-policy batch of a torch-native env (rlpipe/torch_envs.py) collected by
a plain loop over one step function (the policy, the env's dynamics, the time limit and the
auto-reset), compiled with the policy when `compile` is set.

Why not TorchRL's `Collector` here: each of its steps goes through `EnvBase.step_and_maybe_reset`,
the transforms' step and reset processing, the policy's TensorDict call and a TensorDict per step:
fixed costs far above these envs' few array ops a step, where this loop, compiled, takes much less
of an iteration (docs/implementation.md, "The compiled rollout"). So the step is one function of
tensors, and the batch is assembled once per iteration in the collector's layout ([copies, time],
the same keys): the loss, GAE and the trainer see no difference.

What stays the same as the collector's path:
- each copy's reset states come from its own Gymnasium-seeded Generator in the same order: the
  next one is drawn as soon as the previous is used, outside the compiled step;
- the actions are the policy's samples from torch's global stream, one draw of the whole batch per
  step as the collector's policy call makes it (`fallback_random`: compiled, the same aten draws);
- exact resume: the env keeps its state, step counters and Generators (rlpipe/envs/state.py saves them)
  and the carried observation and next reset states are `_carrier`, as the collector's.
What differs: compiled, the env steps in torch float64 (the NumPy path is bitwise Gymnasium's;
torch's `cos` differs from libm's in the last bit for some arguments) and inductor may round
the policy's float32 sums otherwise, so episodes drift apart from the eager path's after a while
(`tests/test_rollout.py` bounds it). Eager (`compile: false`) it is the collector's path exactly.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.envs import EnvBase, ExplorationType, TransformedEnv, set_exploration_type

from rlpipe.envs import env_keys
from rlpipe.errors import ConfigError
from rlpipe.torch_envs import ClassicControlEnv
from rlpipe.update import compile_step

TRANSFORMING_KEYS = ("reward_shaping", "truncation_is_terminal", "normalize_observations", "observation_stats_steps")


def check(tree: dict, spec) -> None:
    """The config-time refusals (a resolved config tree, its algorithm's spec): before the run
    directory is made."""
    env = tree["env"]
    if not spec.compiled_rollout:
        raise ConfigError(f"collector=rollout collects on-policy batches without random warm-up frames, which "
                          f"algo={spec.name} does not train on; use collector=sync")
    if env.get("backend") != "torch":
        raise ConfigError(f"collector=rollout steps the torch-native envs (env.backend=torch: mountaincar, cartpole, "
                          f"acrobot, pendulum), not env.backend={env.get('backend')}; use collector=sync")
    transforming = [key for key in TRANSFORMING_KEYS if env.get(key)]
    if transforming:
        raise ConfigError(f"collector=rollout steps the env without transforms, and env.{transforming[0]}="
                          f"{env[transforming[0]]} adds one; use collector=sync")


class Rollout:
    """An iterator of batches [copies, time] like TorchRL's `Collector`, for on-policy agents on
    torch-native envs without transforms."""

    def __init__(self, create_env_fn: Callable[[], EnvBase], policy, frames_per_batch: int, total_frames: int,
                 init_random_frames: int = 0, postproc=None, compile: bool = True, **_):
        env = create_env_fn() if callable(create_env_fn) else None
        base = env.base_env if isinstance(env, TransformedEnv) else env
        if not isinstance(base, ClassicControlEnv):
            raise ConfigError("collector=rollout steps the torch-native envs (env.backend=torch: mountaincar, "
                              "cartpole, acrobot, pendulum); use collector=sync")
        if isinstance(env, TransformedEnv) and len(env.transform) > 0:
            raise ConfigError("collector=rollout steps the env without transforms (reward shaping, observation "
                              f"normalisation: {env.transform}); use collector=sync")
        if init_random_frames:
            raise ConfigError("collector=rollout collects on-policy batches (algo=a2c, algo=ppo): it has no random "
                              "warm-up frames; use collector=sync")
        if frames_per_batch % base.num_envs:
            raise ConfigError(f"collector=rollout: {frames_per_batch} frames per batch is not a whole number of steps "
                              f"of {base.num_envs} env copies")
        self.env, self.base, self.policy, self.postproc = env, base, policy, postproc
        self.keys = env_keys(base)
        self.steps_per_batch = frames_per_batch // base.num_envs
        self.batches = total_frames // frames_per_batch
        if compile:
            base.xp = torch  # traced ops: the env's torch path
            self.step = compile_step(self._step, {"fallback_random": True}, module_guards=False, dynamic=False)
        else:
            self.step = self._step
        first = base.reset()
        self._carrier = TensorDict({"observation": first[self.keys.observation], "reset_state": self._draw_resets()},
                                   batch_size=base.batch_size)

    def _draw_resets(self, which: list[int] | None = None) -> torch.Tensor:
        """The next reset state of each copy in `which` (all: None), from its own Generator."""
        rngs = self.base.rngs if which is None else [self.base.rngs[i] for i in which]
        drawn = np.stack([self.base.initial_state(rng) for rng in rngs])
        return torch.from_numpy(drawn).to(self.base.device, torch.float64)

    def _step(self, observation: torch.Tensor, state: torch.Tensor, steps: torch.Tensor, reset_state: torch.Tensor):
        """One step of every copy: the policy's outputs, the transition, and the carried state,
        step counters and observation (reset where the episode ended)."""
        base = self.base
        keys = self.keys
        out = self.policy(TensorDict({keys.observation: observation}, batch_size=observation.shape[:1]))
        xp = base.xp
        new_state, reward, terminated = base.dynamics(xp, base._array(state), base._array(out[keys.action]))
        new_state, reward, terminated = base._tensor(new_state), base._tensor(reward), base._tensor(terminated)
        steps = steps + 1
        truncated = steps >= base.max_episode_steps
        done = terminated | truncated
        next_observation = base._tensor(base.observation(xp, base._array(new_state)))
        carried = torch.where(done[:, None], reset_state, new_state)
        carried_observation = base._tensor(base.observation(xp, base._array(carried)))
        policy_out = {key: out[key] for key in out.keys() if key != keys.observation}
        return (policy_out, next_observation, reward.to(torch.float32)[:, None], terminated[:, None],
                truncated[:, None], carried, torch.where(done, 0, steps), carried_observation)

    def __iter__(self):
        for _ in range(self.batches):
            yield self._batch()

    def _batch(self) -> TensorDictBase:
        base, carrier, keys = self.base, self._carrier, self.keys
        observation, reset_state = carrier["observation"], carrier["reset_state"].clone()
        state, steps = base.state, base.steps
        rows: dict[str, list[torch.Tensor]] = {}
        with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
            for _ in range(self.steps_per_batch):
                policy_out, next_obs, reward, terminated, truncated, state, steps, carried_obs = self.step(
                    observation, state, steps, reset_state)
                done = terminated | truncated
                for key, value in ((keys.observation, observation), *policy_out.items(),
                                   (keys.next(keys.observation), next_obs), (keys.next(keys.reward), reward),
                                   (keys.next(keys.terminated), terminated), (keys.next(keys.truncated), truncated),
                                   (keys.next(keys.done), done)):
                    rows.setdefault(key, []).append(value)
                ended = done[:, 0].nonzero().flatten().tolist()  # the reset states used: draw the next ones
                if ended:
                    reset_state[ended] = self._draw_resets(ended)
                observation = carried_obs
        base.state, base.steps = state, steps
        base.fresh.fill_(False)
        carrier.set("observation", observation)
        carrier.set("reset_state", reset_state)
        batch = TensorDict({key: torch.stack(values, 1) for key, values in rows.items()},
                           batch_size=(base.num_envs, self.steps_per_batch))
        flags = torch.zeros(base.num_envs, self.steps_per_batch, 1, dtype=torch.bool, device=base.device)
        batch.update({keys.done: flags, keys.terminated: flags.clone(), keys.truncated: flags.clone()})
        return self.postproc(batch) if self.postproc is not None else batch

    # What the trainer calls on a collector.
    def shutdown(self) -> None:
        if self.env is not None:
            self.env.close()

    def update_policy_weights_(self, *_, **__) -> None:  # the policy is the trainer's own module
        return None

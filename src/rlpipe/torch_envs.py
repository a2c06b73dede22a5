"""Classic-control envs as batched TorchRL `EnvBase`s in torch (`env.backend: torch`).

TorchRL's per-call cost is fixed, so stepping K members x N copies in one call pays off only if the
physics of all copies is cheap: a Python loop over Gymnasium copies costs ~17 us per MountainCar
copy. Here a step of every copy is a few tensor ops. TorchRL ships only `PendulumEnv` in this form,
so these are ours.

Each env reproduces Gymnasium's exactly, and `tests/test_torch_envs.py` checks it step by step:
- the state is float64 and every update is Gymnasium's expression in Gymnasium's order; cos and
  sin are numpy's on the CPU (torch's float64 `cos` differs from libm's in ~0.2% of arguments);
- each copy owns a numpy Generator seeded as Gymnasium seeds an env (`seeding.np_random`), and
  draws its reset state as Gymnasium's `reset` does, so the same seeds give the same episodes;
- the time limit truncates as Gymnasium's `TimeLimit` (`truncated` once `max_episode_steps`
  steps have run; `terminated` and `truncated` may both be set).
Env parameters (MountainCar's force and gravity, CartPole's masses...) are constructor arguments.
"""

from __future__ import annotations

import json
import math

import numpy as np
import torch
from gymnasium.utils import seeding
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase


def _trig(fn: str, x: torch.Tensor) -> torch.Tensor:
    """numpy's cos/sin on the CPU (bitwise Gymnasium's), torch's on other devices."""
    if x.device.type == "cpu":
        return torch.from_numpy(getattr(np, fn)(x.numpy()))
    return getattr(torch, fn)(x)


class ClassicControlEnv(EnvBase):
    """`num_envs` copies of one classic-control env, batch [num_envs]. Subclasses give the
    observation bounds, the action count, `initial_state(rng)` and `dynamics(state, action)`."""

    obs_low: list[float]
    obs_high: list[float]
    num_actions: int
    state_size: int

    def __init__(self, num_envs: int, max_episode_steps: int, device: str | torch.device = "cpu"):
        super().__init__(device=device, batch_size=torch.Size([num_envs]))
        self.num_envs, self.max_episode_steps = num_envs, max_episode_steps
        low = torch.tensor(self.obs_low, dtype=torch.float32).expand(num_envs, -1)
        high = torch.tensor(self.obs_high, dtype=torch.float32).expand(num_envs, -1)
        self.observation_spec = Composite(observation=Bounded(low, high, shape=low.shape, device=device),
                                          shape=(num_envs,))
        self.action_spec = Categorical(self.num_actions, shape=(num_envs,), device=device)
        self.reward_spec = Unbounded(shape=(num_envs, 1), device=device)
        flag = Categorical(2, shape=(num_envs, 1), dtype=torch.bool, device=device)
        self.done_spec = Composite(done=flag, terminated=flag.clone(), truncated=flag.clone(), shape=(num_envs,))
        self.state = torch.zeros(num_envs, self.state_size, dtype=torch.float64, device=device)
        self.steps = torch.zeros(num_envs, dtype=torch.int64, device=device)
        self._set_seed(None)

    # Gymnasium's reset of one copy: its state drawn from its own Generator (numpy float64).
    def initial_state(self, rng: np.random.Generator) -> np.ndarray:
        raise NotImplementedError

    def dynamics(self, state: torch.Tensor, action: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(next state, terminated) for every copy; the reward is a constant per env (`reward`)."""
        raise NotImplementedError

    reward: float

    def _set_seed(self, seed: int | list[int] | None) -> None:
        """Copy i is seeded `seed + i` (Gymnasium's vector seeding), or `seed[i]` from a list, and
        reset: as TorchRL's `GymWrapper.set_seed` resets a Gymnasium env with `reset(seed=...)`."""
        seeds = seed if isinstance(seed, list) else [None if seed is None else seed + i for i in range(self.num_envs)]
        if len(seeds) != self.num_envs:
            raise ValueError(f"{len(seeds)} seeds for {self.num_envs} env copies")
        self.rngs = [seeding.np_random(s)[0] for s in seeds]
        self._reset_copies(list(range(self.num_envs)))

    def _reset_copies(self, which: list[int]) -> None:
        if not which:
            return
        fresh = torch.from_numpy(np.stack([self.initial_state(self.rngs[i]) for i in which])).to(self.device)
        if len(which) == self.num_envs:
            self.state.copy_(fresh)
            self.steps.zero_()
        else:
            index = torch.as_tensor(which, device=self.device)
            self.state[index] = fresh
            self.steps[index] = 0

    def _reset(self, tensordict: TensorDictBase | None = None, seed: int | list[int] | None = None,
               **kwargs) -> TensorDictBase:
        if seed is not None:  # reset(seed=...), as Gymnasium's: reseed every copy and reset them all
            self._set_seed(seed)
        else:
            mask = None if tensordict is None else tensordict.get("_reset", None)
            self._reset_copies(list(range(self.num_envs)) if mask is None
                               else mask.reshape(-1).nonzero().flatten().tolist())
        false = torch.zeros(self.num_envs, 1, dtype=torch.bool, device=self.device)
        return TensorDict({"observation": self.state.float(), "done": false, "terminated": false.clone(),
                           "truncated": false.clone()}, batch_size=self.batch_size, device=self.device)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        self.state, terminated = self.dynamics(self.state, tensordict.get("action"))
        self.steps += 1
        terminated = terminated.unsqueeze(-1)
        truncated = (self.steps >= self.max_episode_steps).unsqueeze(-1)
        reward = torch.full((self.num_envs, 1), self.reward, dtype=torch.float32, device=self.device)
        return TensorDict({"observation": self.state.float(), "reward": reward, "done": terminated | truncated,
                           "terminated": terminated, "truncated": truncated},
                          batch_size=self.batch_size, device=self.device)

    # Exact resume (rlpipe/env_state.py): the state, the step counters and every copy's Generator.
    def snapshot(self) -> dict:
        return {"state": self.state.cpu().clone(), "steps": self.steps.cpu().clone(),
                "rngs": [json.dumps(r.bit_generator.state) for r in self.rngs]}

    def restore(self, saved: dict) -> None:
        self.state.copy_(saved["state"])
        self.steps.copy_(saved["steps"])
        for rng, state in zip(self.rngs, saved["rngs"], strict=True):
            rng.bit_generator.state = json.loads(state)


class MountainCarEnv(ClassicControlEnv):
    """Gymnasium's MountainCar-v0 (`gymnasium/envs/classic_control/mountain_car.py`)."""

    obs_low, obs_high = [-1.2, -0.07], [0.6, 0.07]
    num_actions, state_size, reward = 3, 2, -1.0

    def __init__(self, num_envs: int, max_episode_steps: int = 200, device="cpu", goal_velocity: float = 0.0,
                 force: float = 0.001, gravity: float = 0.0025):
        self.min_position, self.max_position, self.max_speed, self.goal_position = -1.2, 0.6, 0.07, 0.5
        self.goal_velocity, self.force, self.gravity = goal_velocity, force, gravity
        super().__init__(num_envs, max_episode_steps, device)

    def initial_state(self, rng):
        return np.array([rng.uniform(low=-0.6, high=-0.4), 0])

    def dynamics(self, state, action):
        position, velocity = state[:, 0], state[:, 1]
        push = (action - 1).to(torch.float64) * self.force
        velocity = velocity + (push + _trig("cos", 3 * position) * (-self.gravity))
        velocity = velocity.clamp(-self.max_speed, self.max_speed)
        position = (position + velocity).clamp(self.min_position, self.max_position)
        velocity = torch.where((position == self.min_position) & (velocity < 0), 0.0, velocity)
        terminated = (position >= self.goal_position) & (velocity >= self.goal_velocity)
        return torch.stack([position, velocity], -1), terminated


class CartPoleEnv(ClassicControlEnv):
    """Gymnasium's CartPole-v1 (`gymnasium/envs/classic_control/cartpole.py`, Euler integration)."""

    num_actions, state_size, reward = 2, 4, 1.0

    def __init__(self, num_envs: int, max_episode_steps: int = 500, device="cpu", gravity: float = 9.8,
                 masscart: float = 1.0, masspole: float = 0.1, length: float = 0.5, force_mag: float = 10.0):
        self.gravity, self.masscart, self.masspole, self.length, self.force_mag = (gravity, masscart, masspole,
                                                                                    length, force_mag)
        self.total_mass = masspole + masscart
        self.polemass_length = masspole * length
        self.tau, self.theta_threshold_radians, self.x_threshold = 0.02, 12 * 2 * math.pi / 360, 2.4
        f32 = np.finfo(np.float32).max
        self.obs_high = [self.x_threshold * 2, f32, self.theta_threshold_radians * 2, f32]
        self.obs_low = [-h for h in self.obs_high]
        super().__init__(num_envs, max_episode_steps, device)

    def initial_state(self, rng):
        return rng.uniform(low=-0.05, high=0.05, size=(4,))

    def dynamics(self, state, action):
        x, x_dot, theta, theta_dot = state.unbind(-1)
        force = torch.where(action == 1, self.force_mag, -self.force_mag).to(torch.float64)
        costheta, sintheta = _trig("cos", theta), _trig("sin", theta)
        temp = (force + self.polemass_length * (theta_dot * theta_dot) * sintheta) / self.total_mass
        thetaacc = (self.gravity * sintheta - costheta * temp) / (
            self.length * (4.0 / 3.0 - self.masspole * (costheta * costheta) / self.total_mass)
        )
        xacc = temp - self.polemass_length * thetaacc * costheta / self.total_mass
        x, x_dot = x + self.tau * x_dot, x_dot + self.tau * xacc
        theta, theta_dot = theta + self.tau * theta_dot, theta_dot + self.tau * thetaacc
        terminated = ((x < -self.x_threshold) | (x > self.x_threshold) | (theta < -self.theta_threshold_radians)
                      | (theta > self.theta_threshold_radians))
        return torch.stack([x, x_dot, theta, theta_dot], -1), terminated


# Gymnasium ids with a torch port (env.backend=torch).
TORCH_ENVS: dict[str, type[ClassicControlEnv]] = {"MountainCar-v0": MountainCarEnv, "CartPole-v1": CartPoleEnv}

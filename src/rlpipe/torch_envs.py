"""Classic-control envs as batched TorchRL `EnvBase`s on torch tensors (`env.backend: torch`).

TorchRL's per-call cost is fixed, so stepping K members x N copies in one call pays off only if the
physics of all copies is cheap, and a Python loop over Gymnasium copies costs time per copy. Here a
step of every copy is a few array ops (docs/implementation.md, "Torch-native classic-control envs",
"Squares as libm's pow"). TorchRL ships only `PendulumEnv` in this form, so these are ours.

Each env reproduces Gymnasium's exactly, and `tests/test_torch_envs.py` checks it step by step:
- the state is float64 and every update is Gymnasium's expression in Gymnasium's order, with its
  rounding: Acrobot's squares are libm's pow, as NumPy's scalar `x**2` is, not x * x (`_square`);
- on the CPU the physics runs in NumPy on views of the state tensors: bitwise Gymnasium's (torch's
  float64 `cos` differs from libm's in the last bit for some arguments), and for a few copies a
  NumPy step costs less than the same ops in torch, where TorchRL's per-call cost already
  dominates; on other devices it runs in torch, as the same code (each env's `dynamics` takes the
  array module, `np` or `torch`);
- each copy owns a numpy Generator seeded as Gymnasium seeds an env (`seeding.np_random`), and
  draws its reset state as Gymnasium's `reset` does, so the same seeds give the same episodes;
- the time limit truncates as Gymnasium's `TimeLimit` (`truncated` once `max_episode_steps`
  steps have run; `terminated` and `truncated` may both be set).
Env parameters (MountainCar's force and gravity, CartPole's masses...) are constructor arguments.
"""

from __future__ import annotations

import functools
import json
import math
from types import ModuleType

import numpy as np
import torch
from gymnasium.utils import seeding
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase


class ClassicControlEnv(EnvBase):
    """`num_envs` copies of one classic-control env, batch [num_envs]. Subclasses give the
    observation bounds, the action count (or `max_action` for a continuous [-max, max] action),
    `initial_state(rng)`, `dynamics(xp, state, action)` and `observation(xp, state)`, where `xp` is
    the array module the step runs in (`np` on the CPU, else `torch`) and the arrays are its own."""

    obs_low: list[float]
    obs_high: list[float]
    num_actions: int | None = None
    max_action: float | None = None
    state_size: int

    def __init__(self, num_envs: int, max_episode_steps: int, device: str | torch.device = "cpu"):
        super().__init__(device=device, batch_size=torch.Size([num_envs]))
        self.num_envs, self.max_episode_steps = num_envs, max_episode_steps
        low = torch.tensor(self.obs_low, dtype=torch.float32).expand(num_envs, -1)
        high = torch.tensor(self.obs_high, dtype=torch.float32).expand(num_envs, -1)
        self.observation_spec = Composite(observation=Bounded(low, high, shape=low.shape, device=device),
                                          shape=(num_envs,))
        if self.num_actions is not None:
            self.action_spec = Categorical(self.num_actions, shape=(num_envs,), device=device)
        else:
            self.action_spec = Bounded(-self.max_action, self.max_action, shape=(num_envs, 1), device=device)
        self.reward_spec = Unbounded(shape=(num_envs, 1), device=device)
        flag = Categorical(2, shape=(num_envs, 1), dtype=torch.bool, device=device)
        self.done_spec = Composite(done=flag, terminated=flag.clone(), truncated=flag.clone(), shape=(num_envs,))
        self.state = torch.zeros(num_envs, self.state_size, dtype=torch.float64, device=device)
        self.steps = torch.zeros(num_envs, dtype=torch.int64, device=device)
        self.fresh = torch.ones(num_envs, dtype=torch.bool, device=device)  # reset, not stepped since
        self._numpy = self.state.device.type == "cpu"  # a flag, not the module: envs must pickle
        self._set_seed(None)

    @property
    def xp(self) -> ModuleType:
        """The array module a step runs in: NumPy on the CPU, torch elsewhere."""
        return np if self._numpy else torch

    @xp.setter
    def xp(self, module: ModuleType) -> None:
        self._numpy = module is np

    # Gymnasium's reset of one copy: its state drawn from its own Generator (numpy float64).
    def initial_state(self, rng: np.random.Generator) -> np.ndarray:
        raise NotImplementedError

    def dynamics(self, xp: ModuleType, state, action) -> tuple:
        """(next state, reward [num_envs] float64, terminated [num_envs]) for every copy."""
        raise NotImplementedError

    def observation(self, xp: ModuleType, state):
        return xp.asarray(state, dtype=xp.float32)  # Gymnasium's np.array(state, dtype=np.float32)

    def _array(self, x: torch.Tensor):
        """A tensor as the step's array: on the CPU a NumPy view of it (no copy), else itself."""
        return x.detach().numpy() if self.xp is np else x

    def _tensor(self, x) -> torch.Tensor:
        return torch.from_numpy(x) if self.xp is np else x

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
        drawn = np.stack([self.initial_state(self.rngs[i]) for i in which])
        fresh = torch.from_numpy(drawn).to(self.device, torch.float64)
        if len(which) == self.num_envs:
            self.state.copy_(fresh)
            self.steps.zero_()
            self.fresh.fill_(True)
        else:
            index = torch.as_tensor(which, device=self.device)
            self.state[index] = fresh
            self.steps[index] = 0
            self.fresh[index] = True

    def _reset(self, tensordict: TensorDictBase | None = None, seed: int | list[int] | None = None,
               **kwargs) -> TensorDictBase:
        if seed is not None:  # reset(seed=...), as Gymnasium's: reseed every copy and reset them all
            self._set_seed(seed)
        else:
            mask = None if tensordict is None else tensordict.get("_reset", None)
            self._reset_copies(list(range(self.num_envs)) if mask is None
                               else mask.reshape(-1).nonzero().flatten().tolist())
        false = torch.zeros(self.num_envs, 1, dtype=torch.bool, device=self.device)
        observation = self._tensor(self.observation(self.xp, self._array(self.state)))
        return TensorDict({"observation": observation, "done": false, "terminated": false.clone(),
                           "truncated": false.clone()}, batch_size=self.batch_size, device=self.device)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        xp = self.xp
        state, reward, terminated = self.dynamics(xp, self._array(self.state), self._array(tensordict.get("action")))
        steps = self._array(self.steps)
        steps += 1  # in place: on the CPU through the view
        self.fresh.fill_(False)
        self.state = self._tensor(state)
        terminated, truncated = terminated[:, None], (steps >= self.max_episode_steps)[:, None]
        out = {"observation": self.observation(xp, state), "reward": xp.asarray(reward, dtype=xp.float32)[:, None],
               "done": terminated | truncated, "terminated": terminated, "truncated": truncated}
        return TensorDict({k: self._tensor(v) for k, v in out.items()}, batch_size=self.batch_size, device=self.device)

    # Exact resume (rlpipe/envs/state.py): the state, the step counters and every copy's Generator.
    def snapshot(self) -> dict:
        return {"state": self.state.cpu().clone(), "steps": self.steps.cpu().clone(), "fresh": self.fresh.cpu().clone(),
                "rngs": [json.dumps(r.bit_generator.state) for r in self.rngs]}

    def restore(self, saved: dict) -> None:
        self.state.copy_(saved["state"])
        self.steps.copy_(saved["steps"])
        self.fresh.copy_(saved["fresh"])
        for rng, state in zip(self.rngs, saved["rngs"], strict=True):
            rng.bit_generator.state = json.loads(state)


class MountainCarEnv(ClassicControlEnv):
    """Gymnasium's MountainCar-v0 (`gymnasium/envs/classic_control/mountain_car.py`)."""

    obs_low, obs_high = [-1.2, -0.07], [0.6, 0.07]
    num_actions, state_size = 3, 2

    def __init__(self, num_envs: int, max_episode_steps: int = 200, device="cpu", goal_velocity: float = 0.0,
                 force: float = 0.001, gravity: float = 0.0025):
        self.min_position, self.max_position, self.max_speed, self.goal_position = -1.2, 0.6, 0.07, 0.5
        self.goal_velocity, self.force, self.gravity = goal_velocity, force, gravity
        super().__init__(num_envs, max_episode_steps, device)

    def initial_state(self, rng):
        return np.array([rng.uniform(low=-0.6, high=-0.4), 0])

    def dynamics(self, xp, state, action):
        position, velocity = state[:, 0], state[:, 1]
        push = xp.asarray(action - 1, dtype=xp.float64) * self.force
        velocity = velocity + (push + xp.cos(3 * position) * (-self.gravity))
        velocity = xp.clip(velocity, -self.max_speed, self.max_speed)
        position = xp.clip(position + velocity, self.min_position, self.max_position)
        velocity = xp.where((position == self.min_position) & (velocity < 0), 0.0, velocity)
        terminated = (position >= self.goal_position) & (velocity >= self.goal_velocity)
        return xp.stack([position, velocity], -1), xp.full_like(position, -1.0), terminated


class CartPoleEnv(ClassicControlEnv):
    """Gymnasium's CartPole-v1 (`gymnasium/envs/classic_control/cartpole.py`, Euler integration)."""

    num_actions, state_size = 2, 4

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

    def dynamics(self, xp, state, action):
        x, x_dot, theta, theta_dot = state[:, 0], state[:, 1], state[:, 2], state[:, 3]
        force = xp.asarray(xp.where(action == 1, self.force_mag, -self.force_mag), dtype=xp.float64)
        costheta, sintheta = xp.cos(theta), xp.sin(theta)
        temp = (force + self.polemass_length * (theta_dot * theta_dot) * sintheta) / self.total_mass
        thetaacc = (self.gravity * sintheta - costheta * temp) / (
            self.length * (4.0 / 3.0 - self.masspole * (costheta * costheta) / self.total_mass)
        )
        xacc = temp - self.polemass_length * thetaacc * costheta / self.total_mass
        x, x_dot = x + self.tau * x_dot, x_dot + self.tau * xacc
        theta, theta_dot = theta + self.tau * theta_dot, theta_dot + self.tau * thetaacc
        terminated = ((x < -self.x_threshold) | (x > self.x_threshold) | (theta < -self.theta_threshold_radians)
                      | (theta > self.theta_threshold_radians))
        return xp.stack([x, x_dot, theta, theta_dot], -1), xp.ones_like(x), terminated


class PendulumEnv(ClassicControlEnv):
    """Gymnasium's Pendulum-v1 (`gymnasium/envs/classic_control/pendulum.py`): the torque is float32
    as Gymnasium receives it, and its terms are float32 where NumPy 2's promotion keeps them so."""

    max_action, state_size = 2.0, 2
    obs_low, obs_high = [-1.0, -1.0, -8.0], [1.0, 1.0, 8.0]

    def __init__(self, num_envs: int, max_episode_steps: int = 200, device="cpu", g: float = 10.0):
        self.max_speed, self.max_torque, self.dt, self.g, self.m, self.l = 8, 2.0, 0.05, g, 1.0, 1.0
        super().__init__(num_envs, max_episode_steps, device)

    def initial_state(self, rng):
        high = np.array([np.pi, 1.0])
        return rng.uniform(low=-high, high=high)

    def observation(self, xp, state):
        return xp.asarray(xp.stack([xp.cos(state[:, 0]), xp.sin(state[:, 0]), state[:, 1]], -1), dtype=xp.float32)

    def dynamics(self, xp, state, action):
        th, thdot = state[:, 0], state[:, 1]
        u = xp.clip(xp.asarray(action[:, 0], dtype=xp.float32), -self.max_torque, self.max_torque)
        normalized = xp.remainder(th + np.pi, 2 * np.pi) - np.pi
        costs = normalized * normalized + 0.1 * (thdot * thdot) + xp.asarray(0.001 * (u * u), dtype=xp.float64)
        accel = 3 * self.g / (2 * self.l) * xp.sin(th) + xp.asarray(3.0 / (self.m * self.l**2) * u, dtype=xp.float64)
        newthdot = xp.clip(thdot + accel * self.dt, -self.max_speed, self.max_speed)
        newth = th + newthdot * self.dt
        return xp.stack([newth, newthdot], -1), -costs, xp.zeros_like(th, dtype=xp.bool)


@functools.cache
def _power_is_libm() -> bool:
    """Whether NumPy's float64 `power` with an array exponent calls libm's `pow` per element, as NumPy's
    scalar `**` always does: it does on baseline and AVX2 builds, but NumPy may dispatch it to SVML on
    AVX-512 CPUs, which rounds otherwise. The probe holds 4 values where libm's pow(x, 2) is not x * x."""
    probe = np.random.default_rng(0).uniform(-30.0, 30.0, 4096)
    return np.array_equal(np.power(probe, np.full_like(probe, 2.0)), np.array([x**2 for x in probe.tolist()]))


@functools.lru_cache(maxsize=8)
def _twos(shape: tuple[int, ...]) -> np.ndarray:
    twos = np.full(shape, 2.0)
    twos.flags.writeable = False
    return twos


def _square(xp: ModuleType, x):
    """Gymnasium's `x**2` of a NumPy float64 scalar, elementwise: libm's pow(x, 2.0), which is not x * x.
    For some arguments glibc's pow rounds differently from x * x, by an ulp of a float64 that Acrobot's
    chaos grows to a float32 ulp of the observation a few hundred steps later. An array's `x**2` and
    `np.power(x, 2.0)` take NumPy's fast path to x * x; an array exponent gets pow per element, cached,
    at a small cost over x * x. Torch (off the CPU, where the port is not bitwise anyway): x * x."""
    if xp is not np:
        return x * x
    if _power_is_libm():
        return np.power(x, _twos(x.shape))
    return np.array([v**2 for v in x.ravel().tolist()]).reshape(x.shape)  # Python's float ** is libm's pow


class AcrobotEnv(ClassicControlEnv):
    """Gymnasium's Acrobot-v1 (`gymnasium/envs/classic_control/acrobot.py`, "book" dynamics, RK4 over
    one 0.2 s step), every expression in Gymnasium's order, its squares as libm's pow (`_square`)."""

    num_actions, state_size = 3, 4

    def __init__(self, num_envs: int, max_episode_steps: int = 500, device="cpu"):
        self.dt, self.max_vel_1, self.max_vel_2 = 0.2, 4 * math.pi, 9 * math.pi
        self.obs_high = [1.0, 1.0, 1.0, 1.0, self.max_vel_1, self.max_vel_2]
        self.obs_low = [-h for h in self.obs_high]
        super().__init__(num_envs, max_episode_steps, device)

    def initial_state(self, rng):
        return rng.uniform(low=-0.1, high=0.1, size=(4,)).astype(np.float32)  # Gymnasium's reset state is float32

    def observation(self, xp, state):
        def ob(s):
            s0, s1 = s[:, 0], s[:, 1]
            return xp.asarray(xp.stack([xp.cos(s0), xp.sin(s0), xp.cos(s1), xp.sin(s1), s[:, 2], s[:, 3]], -1),
                              dtype=xp.float32)

        out = ob(state)
        fresh = self._array(self.fresh)
        if bool(fresh.any()):  # a float32 reset state: Gymnasium's cos and sin run in float32 on it
            out[fresh] = ob(xp.asarray(state[fresh], dtype=xp.float32))
        return out

    @staticmethod
    def _dsdt(xp, s):
        m1 = m2 = l1 = I1 = I2 = 1.0
        lc1 = lc2 = 0.5
        g = 9.8
        a, theta1, theta2, dtheta1, dtheta2 = s[:, 4], s[:, 0], s[:, 1], s[:, 2], s[:, 3]
        cos2, sin2 = xp.cos(theta2), xp.sin(theta2)
        d1 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * cos2) + I1 + I2
        d2 = m2 * (lc2**2 + l1 * lc2 * cos2) + I2
        phi2 = m2 * lc2 * g * xp.cos(theta1 + theta2 - math.pi / 2.0)
        phi1 = (-m2 * l1 * lc2 * _square(xp, dtheta2) * sin2 - 2 * m2 * l1 * lc2 * dtheta2 * dtheta1 * sin2
                + (m1 * lc1 + m2 * l1) * g * xp.cos(theta1 - math.pi / 2) + phi2)
        ddtheta2 = (a + d2 / d1 * phi1 - m2 * l1 * lc2 * _square(xp, dtheta1) * sin2 - phi2) / (
            m2 * lc2**2 + I2 - _square(xp, d2) / d1)
        ddtheta1 = -(d2 * ddtheta2 + phi1) / d1
        return xp.stack([dtheta1, dtheta2, ddtheta1, ddtheta2, xp.zeros_like(a)], -1)

    def dynamics(self, xp, state, action):
        torque = xp.asarray(action, dtype=xp.float64) - 1.0  # AVAIL_TORQUE = [-1, 0, 1]
        y0 = xp.concatenate([state, torque[:, None]], -1)
        dt = self.dt
        dt2 = dt / 2.0
        k1 = self._dsdt(xp, y0)
        k2 = self._dsdt(xp, y0 + dt2 * k1)
        k3 = self._dsdt(xp, y0 + dt2 * k2)
        k4 = self._dsdt(xp, y0 + dt * k3)
        ns = xp.asarray((y0 + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4))[:, :4], copy=True)
        for i in (0, 1):  # Gymnasium's wrap: subtract / add 2 pi until inside [-pi, pi]
            while bool((ns[:, i] > math.pi).any()):
                ns[:, i] = xp.where(ns[:, i] > math.pi, ns[:, i] - 2 * math.pi, ns[:, i])
            while bool((ns[:, i] < -math.pi).any()):
                ns[:, i] = xp.where(ns[:, i] < -math.pi, ns[:, i] + 2 * math.pi, ns[:, i])
        ns[:, 2] = xp.clip(ns[:, 2], -self.max_vel_1, self.max_vel_1)
        ns[:, 3] = xp.clip(ns[:, 3], -self.max_vel_2, self.max_vel_2)
        terminated = -xp.cos(ns[:, 0]) - xp.cos(ns[:, 1] + ns[:, 0]) > 1.0
        return ns, xp.asarray(xp.where(terminated, 0.0, -1.0), dtype=xp.float64), terminated


# Gymnasium ids with a torch port (env.backend=torch).
TORCH_ENVS: dict[str, type[ClassicControlEnv]] = {"MountainCar-v0": MountainCarEnv, "CartPole-v1": CartPoleEnv,
                                                  "Pendulum-v1": PendulumEnv, "Acrobot-v1": AcrobotEnv}

"""Training-env transforms that TorchRL does not ship: the tutorial's MountainCar reward shaping and
TF-Agents' truncation-as-termination (`conf/env/*.yaml` switch them on)."""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.data import Unbounded
from torchrl.envs import Transform

from rlpipe.errors import ConfigError


class MountainCarShaping(Transform):
    """The tutorial's shaping, on the training env only, from Phi(s) = position_coef * (position +
    position_offset) + velocity_coef * |velocity|:

    - `form: bonus` (the tutorial's): r' = r + Phi(s'). It pays for being high and fast in every
      state, so it can change which policy is optimal.
    - `form: potential`: r' = r + gamma * Phi(s') - Phi(s), with Phi = 0 at a terminal state
      (Ng, Harada and Russell 1999): potential-based, so every policy's return changes by -Phi(s0)
      only and the optimal policy is the unshaped one. `gamma` must be the algorithm's.

    Read from the raw observations (MountainCar's observation is its state, cast to float32), as
    the tutorial's gym `RewardWrapper` reads `unwrapped.state` after stepping. TorchRL ships reward
    scaling and clipping but no observation-dependent shaping, hence this class.
    """

    POTENTIAL = "shaping_potential"  # Phi of the raw observation, carried to the next step as an observation

    def __init__(self, position_coef: float = 0.1, position_offset: float = 1.2, velocity_coef: float = 0.1,
                 form: str = "bonus", gamma: float = 1.0):
        super().__init__(in_keys=["observation", "reward"], out_keys=["reward"])
        if form not in ("bonus", "potential"):
            raise ConfigError(f"env.reward_shaping.form={form!r}: must be bonus or potential")
        self.position_coef = position_coef
        self.position_offset = position_offset
        self.velocity_coef = velocity_coef
        self.form = form
        self.gamma = gamma

    def potential(self, obs: torch.Tensor) -> torch.Tensor:
        return self.position_coef * (obs[..., :1] + self.position_offset) + self.velocity_coef * obs[..., 1:2].abs()

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        after = self.potential(next_tensordict.get("observation"))
        if self.form == "bonus":
            shaping = after
        else:
            # Phi(s) from the last step's raw observation: the root observation here has been through
            # the later transforms (e.g. normalisation) already.
            terminated = next_tensordict.get("terminated").to(after.dtype).reshape(after.shape)
            shaping = self.gamma * (1.0 - terminated) * after - tensordict.get(self.POTENTIAL)
            next_tensordict.set(self.POTENTIAL, after)
        next_tensordict.set("reward", next_tensordict.get("reward") + shaping)
        return next_tensordict

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        if self.form == "potential":
            tensordict_reset.set(self.POTENTIAL, self.potential(tensordict_reset.get("observation")))
        return tensordict_reset

    def transform_observation_spec(self, observation_spec):
        if self.form == "potential":
            obs = observation_spec["observation"]
            observation_spec[self.POTENTIAL] = Unbounded(shape=(*obs.shape[:-1], 1), dtype=obs.dtype, device=obs.device)
        return observation_spec


class TruncationAsTermination(Transform):
    """Marks time-limit truncations as terminal, so value targets do not bootstrap through them.

    This is what TF-Agents' `suite_gym.wrap_env` does to gym's TimeLimit `done` (the tutorial's
    training env); TorchRL keeps the two signals apart, which is the correct default.
    """

    def __init__(self):
        super().__init__(in_keys=["terminated", "truncated"], out_keys=["terminated"])

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        next_tensordict.set("terminated", next_tensordict.get("terminated") | next_tensordict.get("truncated"))
        return next_tensordict

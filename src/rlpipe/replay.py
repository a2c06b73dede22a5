"""The replay buffer the off-policy algorithms share (DQN, SAC): a FIFO `TensorDictReplayBuffer` of
transitions, one storage for all members (rlpipe/members.py), each member writing and drawing only
its own rows. With `n_steps` > 1 each stored transition is an n-step one (`NStepTransitions`)."""

from __future__ import annotations

from functools import partial
from typing import Any

import torch
from tensordict import TensorDict, TensorDictBase, is_tensor_collection
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.data.postprocs import MultiStep
from torchrl.data.replay_buffers.samplers import Sampler
from torchrl.envs import EnvBase, Transform

from rlpipe.envs import EnvKeys, env_keys
from rlpipe.errors import ConfigError
from rlpipe.members import MemberSampler

END_KEYS = ["terminated", "truncated", "done"]  # n-step windows: TorchRL's MultiStep reads these root keys


class NStepTransitions(Transform):
    """The buffer's write transform for n-step returns: along each env copy's time dim (the
    collector's batch is [copies, time], member-major), TorchRL's `MultiStep` gives transition t the
    discounted reward of steps t .. t+n-1, the observation after them, and `steps_to_next_obs`
    (TorchRL's TD0 value estimator discounts the bootstrap by gamma to that power). A window stops
    at its episode's end.

    Why not TorchRL's `MultiStepTransform`, which does this across batches: it holds back exactly n
    steps, so its first write is shorter than the others, and `MemberSampler` needs every write the
    same size; and it keeps step t's own terminated flag on the n-step transition, so a window that
    reaches a termination after step t bootstraps from the terminal observation. Here the last
    whole batches covering n steps wait for the next batch (kept in checkpoints), and the flags are
    those of the window's last step. The rows leave flat, as the 1-D storage holds them."""

    def __init__(self, n_steps: int, gamma: float, keys: EnvKeys):
        super().__init__()
        if not keys.flat:
            raise ConfigError(f"algo.n_steps={n_steps}: n-step returns (TorchRL's MultiStep) read root reward and "
                              f"end keys; this env's are {keys.reward} and {keys.done}: use algo.n_steps=1")
        self.multi_step = MultiStep(gamma, n_steps)
        self.transition_keys = keys.transition()
        self._window: TensorDictBase | None = None

    def _inv_call(self, batch: TensorDictBase) -> TensorDictBase | None:
        batch = batch.select(*self.transition_keys)
        # MultiStep takes the entries of "next" other than rewards and end flags from the window's
        # last step: copies of the flags under other names come out as that step's flags.
        for key in END_KEYS:
            batch["next", f"window_{key}"] = batch["next", key]
        steps = batch.shape[-1]
        held = -(-self.multi_step.n_steps // steps) * steps  # whole batches: every write has `steps` per copy
        steps_so_far = batch if self._window is None else torch.cat([self._window, batch], -1)
        self._window = steps_so_far[..., -held:].copy()
        if steps_so_far.shape[-1] <= held:  # the first batches only fill the window
            return None
        out = self.multi_step(steps_so_far)[..., :-held]
        for key in END_KEYS:
            out["next", key] = out["next", f"window_{key}"]
        # shaped as the reward: TorchRL's C51 loss broadcasts it against the return atoms
        out["steps_to_next_obs"] = out["steps_to_next_obs"].unsqueeze(-1)
        return out.select(*self.transition_keys, "steps_to_next_obs").reshape(-1)

    def get_extra_state(self) -> dict[str, Any]:
        window = self._window
        if window is None:
            return {"window": None}
        return {"window": window.to_dict(), "batch_size": list(window.batch_size),
                "device": None if window.device is None else str(window.device)}

    def set_extra_state(self, state: dict[str, Any]) -> None:
        self._window = None if state["window"] is None else TensorDict(
            state["window"], batch_size=state["batch_size"], device=state["device"])


class TransitionStorage(LazyTensorStorage):
    """TorchRL's `LazyTensorStorage` whose draws gather rows with `index_select`. TensorDict indexes
    every leaf with `tensor[index]`, torch's advanced indexing, which on the CPU gathers small rows
    far slower than `index_select` (docs/implementation.md, "Replay draws gather with index_select").
    Anything but a 1-D tensor of row indices takes TorchRL's own path."""

    def get(self, index):
        if not (isinstance(index, torch.Tensor) and index.ndim == 1 and self.initialized and self.ndim == 1
                and is_tensor_collection(self._storage)):
            return super().get(index)
        rows = self._storage if self._is_full else self._storage[: self._len_along_dim0]
        return rows.apply(lambda x: x.index_select(0, index), batch_size=index.shape)


def available_memory() -> int | None:
    """Bytes the kernel says it can give without swapping (MemAvailable), or None off Linux."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None


def transition_bytes(env: EnvBase) -> int:
    """One stored transition's bytes: the observation and the next one, the action, the reward, the
    end flags, and n-step's step count."""
    def size(spec) -> int:
        return int(torch.Size(spec.shape).numel()) * torch.empty((), dtype=spec.dtype).element_size()

    keys = env_keys(env)
    return 2 * size(env.observation_spec_unbatched[keys.observation]) \
        + size(env.full_action_spec_unbatched[keys.action]) + 4 + len(keys.ends) + 8


def check_memory(row_bytes: int, capacity: int, members: int, what: str = "replay",
                 memory: int | None = None) -> None:
    """One line, before the buffer is allocated, where `capacity` rows per member will not fit in
    the memory this machine has available (a lazily allocated storage would fail only once filled)."""
    need = row_bytes * capacity * members
    memory = available_memory() if memory is None else memory
    if memory is not None and need > memory:
        raise ConfigError(f"algo.buffer_size={capacity} with {members} member(s) needs {need / 2**30:.1f} GiB of "
                          f"{what} ({row_bytes} bytes a transition) and this machine has {memory / 2**30:.1f} GiB "
                          "available: lower algo.buffer_size or num_seeds")


def transition_replay_buffer(capacity: int, batch_size: int, updates_per_batch: int, members: int, device: str,
                             env: EnvBase, n_steps: int = 1, gamma: float = 1.0,
                             sampler: Sampler | None = None) -> TensorDictReplayBuffer:
    """`capacity` and `batch_size` per member. One draw holds all of an iteration's minibatches
    (`Agent.minibatches` splits it): `batch_size x updates_per_batch` rows of each member. With
    `n_steps` > 1 the collector's batches come with their time dim (`transition_postproc`).
    `sampler`: e.g. prioritized draws (rlpipe/prioritized.py); default uniform, per member. `env`
    (one member's): what a transition holds, and the full buffer's size is checked against the
    memory available (CPU storage)."""
    if torch.device(device).type == "cpu":
        check_memory(transition_bytes(env), capacity, members)
    if sampler is None and members > 1:
        sampler = MemberSampler(members, capacity=capacity * members)
    return TensorDictReplayBuffer(
        storage=TransitionStorage(capacity * members, device=device),
        batch_size=batch_size * updates_per_batch * members, sampler=sampler,
        transform=NStepTransitions(n_steps, gamma, env_keys(env)) if n_steps > 1 else None)


def store_transitions(batch: TensorDictBase, keys: EnvKeys) -> TensorDictBase:
    """The collector's postproc: what the buffer keeps, in collection order (member-major)."""
    return batch.select(*keys.transition()).reshape(-1)


def transition_postproc(n_steps: int, env: EnvBase):
    """The collector's postproc for `transition_replay_buffer(n_steps=...)`: flat transitions, or with
    n-step returns the batch as collected, [copies, time], for `NStepTransitions` to run along time."""
    return partial(store_transitions, keys=env_keys(env)) if n_steps == 1 else None

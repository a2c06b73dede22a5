"""The keys an env's tensordicts carry, read from its specs: the one place the algorithms, the
replay buffer, the normalisers and evaluation take them from. An env that nests them (a
multi-agent env's `("agents", "observation")`, `("agents", "reward")`) needs no change elsewhere.

The observation is the observation-spec entry named `observation`, at whatever depth: the specs
also hold what transforms add beside it (a shaping potential, an end-of-life flag, a recurrent
state). The action and reward are the env's own `action_key` and `reward_key`; the end flags are
those in the reward's group, else the root's.
"""

from __future__ import annotations

from dataclasses import dataclass

from tensordict.utils import NestedKey
from torchrl.envs import EnvBase

END_FLAGS = ("done", "terminated", "truncated")


def _parts(key: NestedKey) -> tuple[str, ...]:
    return (key,) if isinstance(key, str) else tuple(key)


def _flat(parts: tuple[str, ...]) -> NestedKey:
    return parts[0] if len(parts) == 1 else parts


@dataclass(frozen=True)
class EnvKeys:
    observation: NestedKey
    action: NestedKey
    reward: NestedKey
    done: NestedKey
    terminated: NestedKey
    truncated: NestedKey

    @staticmethod
    def next(key: NestedKey) -> tuple[str, ...]:
        """The key under the step's `next` tensordict."""
        return ("next", *_parts(key))

    @property
    def ends(self) -> tuple[NestedKey, NestedKey, NestedKey]:
        return self.done, self.terminated, self.truncated

    @property
    def flat(self) -> bool:
        """Whether every key is a root one, as TorchRL's defaults name them."""
        return all(isinstance(k, str) for k in (self.observation, self.action, self.reward, *self.ends))

    def transition(self) -> list[NestedKey]:
        """What a stored transition needs for a TD target; what the policy wrote while acting
        (Q-values, a distribution's parameters) is not kept."""
        return [self.observation, self.action, self.next(self.observation), self.next(self.reward),
                *(self.next(k) for k in (self.terminated, self.truncated, self.done))]

    def point(self, *readers) -> None:
        """Points losses and value estimators at these keys (TorchRL's `set_keys`)."""
        for reader in readers:
            accepted = getattr(type(reader), "_AcceptedKeys", None)
            fields = getattr(accepted, "__dataclass_fields__", {})
            reader.set_keys(**{name: getattr(self, name) for name in ("action", "reward", "done", "terminated")
                               if name in fields})


def env_keys(env: EnvBase) -> EnvKeys:
    """The keys of `env` (any TorchRL env, transformed or not)."""
    observations = [k for k in env.observation_spec.keys(True, True) if _parts(k)[-1] == "observation"]
    if len(observations) != 1:
        raise ValueError(f"an env needs one observation entry named 'observation'; its specs hold {observations}")
    reward = _parts(env.reward_key)
    ends = {}
    for flag in END_FLAGS:
        found = [_parts(k) for k in env.done_keys if _parts(k)[-1] == flag]
        grouped = [k for k in found if k[:-1] == reward[:-1]]
        if not found:
            raise ValueError(f"the env has no {flag!r} entry (its end flags: {env.done_keys})")
        ends[flag] = _flat((grouped or found)[0])
    return EnvKeys(observation=_flat(_parts(observations[0])), action=_flat(_parts(env.action_key)),
                   reward=_flat(reward), **ends)

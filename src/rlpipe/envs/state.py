"""Exact resume for an in-process collector: each env family saves its copies' simulator state
where it keeps plain numbers (`EnvFamily.snapshot`: classic control's state vector, MuJoCo's
integration state, the torch-native ports' tensors, with the RNGs and step counters), and the
collector's carried tensordict. Envs without such a state (Box2D's LunarLander, Atari) and
worker-process collectors are not covered: on resume they start new episodes."""

from __future__ import annotations

from typing import Any

from tensordict import TensorDict
from torchrl.envs import EnvBase

from rlpipe.envs.family import EnvFamily


def collector_snapshot(collector, eval_env: EnvBase, family: EnvFamily) -> dict[str, Any] | None:
    """What an in-process collector and the eval env need to continue exactly; None otherwise."""
    carrier = getattr(collector, "_carrier", None)  # the collector's current step (private in TorchRL)
    if carrier is None or not hasattr(collector, "env"):
        return None
    train, evaluation = family.snapshot(collector.env), family.snapshot(eval_env)
    if train is None or evaluation is None:
        return None
    return {"train": train, "eval": evaluation, "carrier": carrier.to_dict(), "batch_size": list(carrier.batch_size)}


def collector_restore(collector, eval_env: EnvBase, saved: dict[str, Any], family: EnvFamily) -> None:
    family.restore(collector.env, saved["train"])
    family.restore(eval_env, saved["eval"])
    collector._carrier.update(TensorDict(saved["carrier"], batch_size=saved["batch_size"]))

"""What every config dataclass is made of: `setting(default, allowed)` fields, their `Range`s, and
`Checked`, whose `check` refuses a value outside its field's range and then applies the class's
`rules` between fields. Torch-free, so that composing and checking a config imports no ML stack.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from omegaconf import MISSING

from rlpipe.errors import ConfigError


@dataclass(frozen=True)
class Range:
    """A key's allowed values: `ok(value)`, and `allowed`, which completes "it must be ..."."""

    ok: Callable[[Any], bool]
    allowed: str


def count(minimum: int = 1, note: str = "") -> Range:
    return Range(lambda v: v >= minimum, f"an integer >= {minimum}" + (f" ({note})" if note else ""))


def above(bound: float) -> Range:
    return Range(lambda v: v > bound, f"> {bound}")


def at_least(bound: float) -> Range:
    return Range(lambda v: v >= bound, f">= {bound}")


def within(low: float, high: float, brackets: str = "[]") -> Range:
    lo = (lambda v: v >= low) if brackets[0] == "[" else (lambda v: v > low)
    hi = (lambda v: v <= high) if brackets[1] == "]" else (lambda v: v < high)
    return Range(lambda v: lo(v) and hi(v), f"in {brackets[0]}{low}, {high}{brackets[1]}")


def one_of(*choices: str, allowed: str | None = None) -> Range:
    return Range(lambda v: v in choices, allowed or f"{', '.join(choices[:-1])} or {choices[-1]}")


def nullable(r: Range) -> Range:
    """Only the message changes: a None value is never range-checked (its type says if it may be None)."""
    return Range(r.ok, f"{r.allowed} or null")


def number(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


CELLS = Range(lambda v: len(v) > 0 and all(int(n) >= 1 for n in v), "a non-empty list of integers >= 1")
HEAD_CELLS = Range(lambda v: all(int(n) >= 1 for n in v), "a list of integers >= 1 ([]: one linear layer)")
ACTIVATION = one_of("relu", "tanh")  # rlpipe/networks.py ACTIVATIONS
LOSS = one_of("l2", "l1", "smooth_l1")  # TorchRL's distance_loss


def setting(default: Any = MISSING, allowed: Range | None = None) -> Any:
    """A dataclass field with its default (a list or dict is copied for each instance) and its range."""
    if isinstance(default, list | dict):
        return field(default_factory=lambda: copy.deepcopy(default), metadata={"range": allowed})
    return field(default=default, metadata={"range": allowed})


def redefault(parent: type, name: str, default: Any) -> Any:
    """An inherited field with this class's own default; its range stays the parent's (one home)."""
    return setting(default, next(f for f in dataclasses.fields(parent) if f.name == name).metadata["range"])


def nested(schema: type, **defaults: Any) -> Any:
    """A nested config's field; `defaults` replace the class's own (PPO's actor is A2C's class, sized
    and initialised as SB3's)."""
    return field(default_factory=lambda: schema(**copy.deepcopy(defaults)))


def nested_default(f: dataclasses.Field) -> Any:
    """The default instance of a nested config field, or None for any other field."""
    if f.default_factory is dataclasses.MISSING:
        return None
    value = f.default_factory()
    return value if dataclasses.is_dataclass(value) else None


def need(ok: bool, key: str, value: Any, allowed: str) -> None:
    if not ok:
        raise ConfigError(f"{key}={value!r} is out of range: it must be {allowed}")


class Checked:
    """The base of every config class: `check` refuses a value outside its field's range, recursing
    into nested configs, then applies the class's `rules`."""

    checked_first: tuple[str, ...] = ()  # fields that other fields' rules read (a class attribute, not a field)

    def check(self, root: Any, prefix: str = "") -> None:
        for f in sorted(dataclasses.fields(self), key=lambda f: f.name not in self.checked_first):
            value, r = getattr(self, f.name), f.metadata.get("range")
            if isinstance(value, Checked):
                value.check(root, f"{prefix}{f.name}.")
            elif r is not None and value is not None:
                need(r.ok(value), f"{prefix}{f.name}", value, r.allowed)
        self.rules(root, prefix)

    def rules(self, root: Any, prefix: str) -> None:
        """Constraints between fields, or on other groups' values through `root` (the Config); none here."""

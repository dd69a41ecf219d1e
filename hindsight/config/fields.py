"""What each config field may hold, declared beside the field as `typing.Annotated` metadata.

`Range` bounds a number; `Discount` is every learner's gamma (its range, its --help text and
the 1 - 1/T rule, `resolve_discount`, in one place); `Widths`, `Pair`, `NonBlank`,
`TorchDevice`, `EntryPoint` and `OneOf` cover the rest. Each marker says what is wrong with a
value (`problem`: the message naming the key, the value, what is allowed and the fix, or
None); `hindsight.config.checks.check_fields` is the one validator that asks them. This
module imports nothing from the package.
"""

from __future__ import annotations

import re
import typing
from dataclasses import dataclass
from typing import Annotated, Any


def _how_to_set(key: str) -> str:
    return f"give a value in range (--set {key}=VALUE or its flag) or leave it out for the default"


def _num(x: float) -> str:
    return f"{x:g}"


@dataclass(frozen=True)
class Range:
    """A number's interval (gt/ge the low end, lt/le the high end; open where unset) and the
    words of its refusal: `what` before the interval ("a probability"), `unit` after it,
    `none` what null means for a field that may be null, `note` a hint (what 0 does)."""

    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    what: str = ""
    unit: str = ""
    none: str = ""
    note: str = ""

    def allows(self, v: Any) -> bool:
        return v is not None and (
            (self.gt is None or v > self.gt)
            and (self.ge is None or v >= self.ge)
            and (self.lt is None or v < self.lt)
            and (self.le is None or v <= self.le)
        )

    def describe(self) -> str:
        """The allowed values in words: "> 0", "in (0, 1]", "a probability in [0, 1]", ..."""
        low = self.gt if self.gt is not None else self.ge
        high = self.lt if self.lt is not None else self.le
        if low is not None and high is not None:
            left, right = "(" if self.gt is not None else "[", ")" if self.lt is not None else "]"
            interval = f"in {left}{_num(low)}, {_num(high)}{right}"
        elif low is not None:
            interval = f"{'>' if self.gt is not None else '>='} {_num(low)}"
        elif high is not None:
            interval = f"{'<' if self.lt is not None else '<='} {_num(high)}"
        else:
            interval = "a finite number"
        text = " ".join(w for w in (self.what, interval, self.unit) if w)
        text += f" or null ({self.none})" if self.none else ""
        return text + (f" ({self.note})" if self.note else "")

    def problem(self, key: str, value: Any) -> str | None:
        if self.allows(value):
            return None
        return f"{key} must be {self.describe()} (got {value!r}); {_how_to_set(key)}"


POSITIVE = Range(gt=0)
NON_NEGATIVE = Range(ge=0)
AT_LEAST_ONE = Range(ge=1)
PROBABILITY = Range(ge=0, le=1, what="a probability")
UNIT = Range(ge=0, le=1)
TAU = Range(gt=0, le=1)
"""The ranges most fields share."""

DISCOUNT_RULE = "1 - 1/horizon"
DISCOUNT_RANGE = Range(gt=0, le=1, none=DISCOUNT_RULE)


def resolve_discount(gamma: float | None, horizon: int) -> float:
    """A learner's gamma, or when it is None 1 - 1/T for episodes of T steps (openai-baselines
    her's rule; 0.98, the paper's gamma, for the Fetch tasks' T = 50): the one place of it."""
    if gamma is None and horizon < 2:
        raise ValueError(
            f"horizon {horizon} leaves the default gamma, 1 - 1/horizon, at 0: give a horizon "
            "of at least 2, or the learner's own gamma (e.g. --set dqn.gamma=0.9)"
        )
    return gamma if gamma is not None else 1.0 - 1.0 / horizon


@dataclass(frozen=True)
class Discount:
    """A learner's gamma: in (0, 1], or None for `resolve_discount`'s 1 - 1/T. One marker
    gives every gamma field its range and its --help text (`doc`); `example_horizon` adds
    the value the rule gives for one T."""

    example_horizon: int | None = None

    def problem(self, key: str, value: Any) -> str | None:
        return DISCOUNT_RANGE.problem(key, value)

    @property
    def doc(self) -> str:
        T = self.example_horizon
        example = "" if T is None else f" ({_num(resolve_discount(None, T))} for T = {T})"
        return f"Discount; None resolves to {DISCOUNT_RULE}{example}."


Gamma = Annotated[float | None, Discount()]
"""The type of every learner section's gamma."""


@dataclass(frozen=True)
class Widths:
    """Hidden layer widths, each >= 1."""

    def problem(self, key: str, value: Any) -> str | None:
        if all(w >= 1 for w in value):
            return None
        widths = list(value)
        return f"{key} must be positive layer widths (got {widths}); e.g. --set {key}=[256,256]"


@dataclass(frozen=True)
class Pair:
    """[low, high] with low < high (`strict`) or low <= high; `example` is a good value."""

    strict: bool
    example: str

    def problem(self, key: str, value: Any) -> str | None:
        if len(value) == 2 and (value[0] < value[1] or (not self.strict and value[0] == value[1])):
            return None
        order = "<" if self.strict else "<="
        return (
            f"{key} must be [low, high] with low {order} high (got {list(value)}); e.g. --set "
            f"{key}={self.example}"
        )


@dataclass(frozen=True)
class NonBlank:
    """A string with something in it, `what` saying what it names."""

    what: str

    def problem(self, key: str, value: Any) -> str | None:
        if value.strip():
            return None
        return f"{key} must be {self.what} (got {value!r}); {_how_to_set(key)}"


@dataclass(frozen=True)
class TorchDevice:
    """A torch device name (whether this machine has it: `hindsight.device.check_device`)."""

    def problem(self, key: str, value: Any) -> str | None:
        if re.fullmatch(r"cpu|cuda(:\d+)?|mps", value):
            return None
        return f"device {value!r} is not a torch device; use cpu, cuda, cuda:N or mps"


@dataclass(frozen=True)
class EntryPoint:
    """A `module:function` reference."""

    def problem(self, key: str, value: Any) -> str | None:
        return None if ":" in value else f"{key} must be 'module:function' (got {value!r})"


@dataclass(frozen=True)
class OneOf:
    """One of a list of names known only at run time (the registered learners)."""

    choices: tuple[str, ...]

    def problem(self, key: str, value: Any) -> str | None:
        if value in self.choices:
            return None
        return f"unknown {key} {value!r}: choose one of {', '.join(self.choices)}"


FieldRule = Range | Discount | Widths | Pair | NonBlank | TorchDevice | EntryPoint | OneOf
RULE_TYPES = typing.get_args(FieldRule)

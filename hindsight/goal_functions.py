"""An env's goal functions, `compute_reward` and `compute_terminated`, as start-up and replay
call them.

Replay holds goals as float32 rows [B, goal_dim]; `on_flat_goals` hands them to the env's
functions in the env's own format. How a `compute_terminated` answers a batch (one flag per
row, a constant, or one scalar for the whole batch) is decided once here, by `answer_mode`,
for both of its callers: the start-up probe (`envs.probes.probe_terminated`) and a rule built
by hand (`replay.termination.terminated_by`). `RewardGap` counts where the env's step reward
differs from `compute_reward` under the real goal: on random steps at start-up
(`envs.probes`) and on every collected episode (`replay.residual`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

EnvReward = Callable[[np.ndarray, np.ndarray, Any], Any]
"""An env's compute_reward(achieved_goal [B, G], desired_goal [B, G], info) -> rewards [B]."""
TerminatedFn = Callable[[np.ndarray, np.ndarray, Any], Any]
"""compute_terminated(achieved_goal [B, G], desired_goal [B, G], info) -> flags [B]."""
ReachedFn = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""(achieved_goal, desired_goal) flat [B, G] -> [B] bool: the goal is reached (success)."""
GoalFn = Callable[[np.ndarray, np.ndarray, Any], Any]
"""One of the env's goal functions: fn(achieved_goal, desired_goal, info)."""


# The env's goal functions on replay's goals.


class FlatGoals(Protocol):
    """What `on_flat_goals` needs of the run's goal env (`envs.goal_env.FlatGoalEnv`)."""

    @property
    def goal_cast(self) -> np.dtype[Any] | None: ...

    def on_flat_goals(self, fn: GoalFn) -> GoalFn: ...


@dataclass(frozen=True)
class CastGoals:
    """An env goal function called on replay's float32 goal rows [B, G] cast to the env's own
    float dtype (Fetch: float64): for a goal space that is a flat float Box, the cast is all
    that decoding them means."""

    fn: GoalFn
    dtype: np.dtype[Any]

    def __call__(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any) -> Any:
        cast = self.dtype
        return self.fn(np.asarray(achieved_goal, cast), np.asarray(desired_goal, cast), info)


def on_flat_goals(env: FlatGoals, fn: GoalFn) -> GoalFn:
    """`fn` of the env (its compute_reward, compute_terminated) taking replay's flat goals: a
    plain cast when the env's goals allow it (`FlatGoalEnv.goal_cast`; every Fetch task), so
    the sampler calls the env directly, else through the goal env's codecs (one-hot and
    shaped goals, goals an env takes as a column)."""
    dtype = env.goal_cast
    return CastGoals(fn, dtype) if dtype is not None else env.on_flat_goals(fn)


# How compute_terminated answers a batch.


class TerminatedShapeError(ValueError):
    """compute_terminated answered a batch with neither one flag per row nor one scalar."""


def rowwise(fn: TerminatedFn) -> Callable[[np.ndarray, np.ndarray, Any], np.ndarray]:
    """A batch call made of one call per row: for a compute_terminated that is not vectorised."""

    def call(achieved: np.ndarray, desired: np.ndarray, info: Any) -> np.ndarray:
        pairs = zip(achieved, desired, strict=True)
        return np.array([bool(np.asarray(fn(a, d, info)).reshape(-1)[0]) for a, d in pairs])

    return call


def _is_scalar(answer: np.ndarray, rows: int) -> bool:
    """False for one flag per row, True for one scalar; any other shape is refused."""
    if answer.shape == (rows,):
        return False
    if answer.ndim != 0:
        raise TerminatedShapeError(
            f"compute_terminated returned shape {answer.shape} for a batch of {rows} goals; it "
            f"must return one flag per row, shape ({rows},)"
        )
    return True


def answer_mode(
    fn: TerminatedFn, answer: Any, achieved: np.ndarray, desired: np.ndarray, info: Any
) -> tuple[str, str | None]:
    """("env" | "env_rowwise", warning) from `answer`, fn's call on a batch in which some
    rows reach their goal and some do not.

    A [B] answer is vectorised; one scalar that each row's own call agrees with is a constant
    (Fetch answers False); a scalar that the rows contradict comes from a reduction over the
    whole batch (a norm without an axis): then replay calls it row by row, with a warning."""
    answer = np.asarray(answer)
    rows = achieved.shape[0]
    if not _is_scalar(answer, rows):
        return "env", None
    disagree = int((rowwise(fn)(achieved, desired, info) != bool(answer)).sum())
    if not disagree:
        return "env", None
    return "env_rowwise", (
        f"compute_terminated returned one scalar for a batch of {rows} goals, and {disagree} "
        "rows disagree with it: it is not vectorised, so replay calls it once per row (slow); "
        "vectorise it (reduce with axis=-1) to fix"
    )


class BatchTerminated:
    """`fn` called on batches [B, goal_dim] -> flags [B], for a function no start-up probe
    has seen: its first scalar answer is checked (`answer_mode`) on a mixed batch, the
    sampled goals with half the rows made to reach their goal. A constant is spread over
    later batches; otherwise `fn` is called row by row from then on and `warning` says so."""

    def __init__(self, fn: TerminatedFn) -> None:
        self.fn = fn
        self.rowwise = False
        self.checked = False
        self.warning: str | None = None

    def __call__(self, achieved: np.ndarray, desired: np.ndarray, info: Any) -> np.ndarray:
        rows = achieved.shape[0]
        if self.rowwise:
            return rowwise(self.fn)(achieved, desired, info)
        done = np.asarray(self.fn(achieved, desired, info), np.bool_)
        if not _is_scalar(done, rows):
            return done
        if not self.checked:
            self.checked = True
            mixed = achieved.copy()
            half = max(1, rows // 2)
            mixed[:half] = desired[:half]
            answer = self.fn(mixed, desired, info)
            mode, self.warning = answer_mode(self.fn, answer, mixed, desired, info)
            if mode == "env_rowwise":
                self.rowwise = True
                return rowwise(self.fn)(achieved, desired, info)
        return np.full(rows, bool(done.reshape(())))


# Where the env's step reward and compute_reward differ.


RTOL, ATOL = 1e-4, 1e-5
"""A step reward differs from compute_reward beyond float32 rounding of rewards and goals."""
DETECT_STEPS = 3
"""Differing steps that switch detect on: one sparse reward flipped by the float32 rounding of
a goal right at the success threshold is not an env that adds a term."""


@dataclass
class RewardGap:
    """Steps whose env step reward was compared with compute_reward under their real goal."""

    steps: int = 0
    differ: int = 0
    terminal: int = 0
    """Compared steps that ended their episode (terminated, not truncated)."""
    differ_terminal: int = 0
    low: float = 0.0
    """Smallest and largest residual of the differing steps (0 while none differ)."""
    high: float = 0.0
    total: float = 0.0
    """Sum of the residuals of the differing steps."""

    def add(self, stored: np.ndarray, recomputed: np.ndarray, terminal: np.ndarray) -> None:
        """Count steps [N]: the env's rewards, compute_reward's, and which ended an episode.
        Steps where either is not finite are left to the non-finite guards."""
        known = np.isfinite(stored) & np.isfinite(recomputed)
        stored, recomputed, terminal = stored[known], recomputed[known], terminal[known]
        differ = ~np.isclose(stored, recomputed, rtol=RTOL, atol=ATOL)
        residual = (stored - recomputed)[differ]
        if residual.size:
            first = self.differ == 0
            low, high = float(residual.min()), float(residual.max())
            self.low = low if first else min(self.low, low)
            self.high = high if first else max(self.high, high)
            self.total += float(residual.sum())
        self.steps += int(stored.size)
        self.differ += int(differ.sum())
        self.terminal += int(terminal.sum())
        self.differ_terminal += int((differ & terminal).sum())

    def describe(self, steps: str) -> str:
        """One clause: how often, by how much and on which steps they differ. `steps` names
        the compared steps ("random steps", "collected steps")."""
        if not self.steps:
            return f"not checked (no {steps})"
        if not self.differ:
            return f"the env's step rewards agree with compute_reward on {self.steps:,} {steps}"
        by = f"{self.low:g}" if self.low == self.high else f"{self.low:g} to {self.high:g}"
        return (
            f"the env's step reward differs from compute_reward under the real goal on "
            f"{self.differ:,} of {self.steps:,} {steps} ({self.differ / self.steps:.1%}), by "
            f"{by} (mean {self.total / self.differ:g}); {self.differ_terminal:,} of them "
            f"terminal, of {self.terminal:,} terminal steps"
        )

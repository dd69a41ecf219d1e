"""An env's `compute_terminated` as replay calls it, and the termination rule of a run.

How a (maybe new) goal ends a sampled transition is the target's `target.TerminationRule`,
in the mode start-up decided (`GoalEnvInfo.termination`); `rule_for_env` builds it over the
run's flat goals. Whether a `compute_terminated` answers a batch row by row is checked here,
once for both of its callers: the start-up probe (`envs.probes.probe_terminated`) and a rule
built by hand from a bare function (`terminated_by`), which checks on its first scalar answer
instead; one that is not vectorised is called row by row (`rowwise`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from hindsight.replay.target import FlatGoals, TerminatedFn, TerminationRule, on_flat_goals
from hindsight.types import GoalEnvInfo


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


def terminated_by(fn: TerminatedFn) -> TerminationRule:
    """The env rule from a bare compute_terminated on flat goals (a sampler built by hand, no
    start-up probe): its scalar answers are checked once (`BatchTerminated`)."""
    return TerminationRule("env", BatchTerminated(fn))


class GoalFunctions(FlatGoals, Protocol):
    """What the rule reads from the run's goal env (`envs.goal_env.FlatGoalEnv`)."""

    @property
    def unwrapped(self) -> Any: ...

    def reached(self, achieved_goal: np.ndarray, desired_goal: np.ndarray) -> np.ndarray: ...


def rule_for_env(env: GoalFunctions, info: GoalEnvInfo) -> TerminationRule:
    """The rule start-up decided (`info.termination`), over flat goals that reach the env's
    compute_terminated in its own format (`target.on_flat_goals`)."""
    fn = getattr(env.unwrapped, "compute_terminated", None)
    if fn is None:
        return TerminationRule(info.termination, None, env.reached)
    batch_fn = rowwise(fn) if info.termination == "env_rowwise" else fn
    return TerminationRule(info.termination, on_flat_goals(env, batch_fn), env.reached)

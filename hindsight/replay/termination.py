"""How replay decides `terminated` for a sampled transition and its (maybe new) goal.

A relabeled transition is terminal when the env ended it for a reason other than success
(its stored flag is set and the original goal was not reached there: a crash, a fall), or
when its new goal terminates. Only the part of the stored flag that success explains belongs
to the old goal; a crash ends the episode whatever the goal (Stable-Baselines3 keeps the
stored flag too). How the new goal terminates is `GoalEnvInfo.termination`'s rule:

- env / env_rowwise: the env's `compute_terminated` (row by row when it is not vectorised);
- success: the new goal is reached (declared `terminate_on_success`);
- stored: the new goal never ends an episode (real goals keep their stored flag);
- detect: `stored` until rollouts show that episodes end whenever they succeed, then
  `success` (an env that ends episodes on success but has no `compute_terminated`).

Whether a `compute_terminated` answers a batch row by row is checked here too, once for both
of its callers: the start-up probe (`envs.probes.probe_terminated`) and a rule built by hand
from a bare function (`terminated_by`), which checks on its first scalar answer instead.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from hindsight.types import GoalEnvInfo

TerminatedFn = Callable[[np.ndarray, np.ndarray, Any], Any]
"""compute_terminated(achieved_goal [B, G], desired_goal [B, G], info) -> flags [B]."""
ReachedFn = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""(achieved_goal, desired_goal) flat [B, G] -> [B] bool: the goal is reached (success)."""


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


class Termination(Protocol):
    """(next achieved goal, goal, stored flag, relabeled, stored success), each [N] or
    [N, goal_dim] -> terminated [N] for the goal each row carries."""

    def __call__(
        self,
        next_achieved: np.ndarray,
        goal: np.ndarray,
        stored: np.ndarray,
        relabeled: np.ndarray,
        stored_success: np.ndarray,
    ) -> np.ndarray: ...


class TerminationRule:
    """The rule of `mode` (see the module docstring). `terminated` is compute_terminated on
    flat goals (env modes); `reached` tells success for flat goals (success and detect)."""

    def __init__(
        self,
        mode: str = "stored",
        terminated: TerminatedFn | None = None,
        reached: ReachedFn | None = None,
    ) -> None:
        if mode in ("env", "env_rowwise") and terminated is None:
            raise ValueError(f"termination {mode!r} needs a compute_terminated")
        if mode in ("success", "detect") and reached is None:
            raise ValueError(f"termination {mode!r} needs to know when a goal is reached")
        self.mode = mode
        self.terminated = terminated
        self.reached = reached
        self.counts = {"success_end": 0, "other_end": 0, "success_go_on": 0}
        """Detect mode: real steps that ended on success, ended otherwise, went on after one."""

    @property
    def active(self) -> str:
        """The rule in force now (detect resolves to success or stored)."""
        if self.mode != "detect":
            return self.mode
        c = self.counts
        # Ends for other reasons (crashes) are allowed: they keep their stored flag anyway.
        on_success = c["success_end"] > 0 and c["success_go_on"] == 0
        return "success" if on_success else "stored"

    def __call__(
        self,
        next_achieved: np.ndarray,
        goal: np.ndarray,
        stored: np.ndarray,
        relabeled: np.ndarray,
        stored_success: np.ndarray,
    ) -> np.ndarray:
        """terminated [B] for flat goals [B, goal_dim]. `stored` is the env's flag and
        `stored_success` the success of the same step, both under the real goal."""
        ended_otherwise = stored & ~stored_success
        return self.goal_terminated(next_achieved, goal, stored, relabeled) | ended_otherwise

    def goal_terminated(
        self, next_achieved: np.ndarray, goal: np.ndarray, stored: np.ndarray, relabeled: np.ndarray
    ) -> np.ndarray:
        """[B]: whether reaching `goal`'s state ends the episode, by the rule in force."""
        mode = self.active
        if mode in ("env", "env_rowwise"):
            done = np.asarray(self.terminated(next_achieved, goal, {}), np.bool_)  # type: ignore[misc]
            if done.ndim == 0:  # a continuing task's constant answer (Fetch returns False)
                return np.full(stored.shape, bool(done))
            return done.reshape(stored.shape)
        if mode == "success":
            return self.reached(next_achieved, goal)  # type: ignore[misc]
        return stored & ~relabeled

    def observe(
        self, terminated: np.ndarray, success: np.ndarray, length: np.ndarray
    ) -> str | None:
        """Count new episodes ([E, T] flags, [E] lengths); a message when the rule changes."""
        if self.mode != "detect":
            return None
        before = self.active
        real = np.arange(terminated.shape[1])[None, :] < length[:, None]
        ended, won = terminated & real, (success > 0.5) & real
        self.counts["success_end"] += int((ended & won).sum())
        self.counts["other_end"] += int((ended & ~won).sum())
        self.counts["success_go_on"] += int((won & ~ended).sum())
        after = self.active
        if after == before:
            return None
        if after == "success":
            return (
                "termination detected from rollouts: episodes end whenever they succeed, so "
                "relabeled transitions now terminate when they reach their goal"
            )
        return (
            "termination detected from rollouts: an episode went on after success, so "
            "reaching a relabeled goal no longer ends its transition"
        )

    def state_dict(self) -> dict[str, Any]:
        return dict(self.counts)

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.counts.update({k: int(v) for k, v in state.items()})


def terminated_by(fn: TerminatedFn) -> TerminationRule:
    """The env rule from a bare compute_terminated on flat goals (a sampler built by hand, no
    start-up probe): its scalar answers are checked once (`BatchTerminated`)."""
    return TerminationRule("env", BatchTerminated(fn))


class GoalFunctions(Protocol):
    """What the rule reads from the run's goal env (`envs.goal_env.FlatGoalEnv`)."""

    @property
    def unwrapped(self) -> Any: ...

    def env_goals(self, flat: np.ndarray) -> np.ndarray: ...

    def reached(self, achieved_goal: np.ndarray, desired_goal: np.ndarray) -> np.ndarray: ...


def rule_for_env(env: GoalFunctions, info: GoalEnvInfo) -> TerminationRule:
    """The rule start-up decided (`info.termination`), over flat goals decoded to the env's
    own format for its compute_terminated."""
    fn = getattr(env.unwrapped, "compute_terminated", None)
    if fn is None:
        return TerminationRule(info.termination, None, env.reached)
    batch_fn = rowwise(fn) if info.termination == "env_rowwise" else fn

    def terminated(achieved: np.ndarray, desired: np.ndarray, extra: Any) -> Any:
        return batch_fn(env.env_goals(achieved), env.env_goals(desired), extra)

    return TerminationRule(info.termination, terminated, env.reached)

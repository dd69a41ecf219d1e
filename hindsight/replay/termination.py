"""How a goal ends its sample's episode: the termination rule of a run.

`TerminationRule` decides it in the mode start-up chose (`GoalEnvInfo.termination`), and
`rule_for_env` builds it over the run's flat goals; `terminated_at` asks it for stored
transitions. How the env's own `compute_terminated` answers a batch (row by row or
vectorised) is decided in `hindsight.goal_functions`, for the start-up probe and for a rule
built by hand from a bare function (`terminated_by`) alike.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from hindsight.goal_functions import (
    BatchTerminated,
    FlatGoals,
    ReachedFn,
    TerminatedFn,
    on_flat_goals,
    rowwise,
)
from hindsight.replay.storage import EpisodeStorage
from hindsight.types import GoalEnvInfo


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
    """How a goal ends its sample's episode, by `mode`:

    - env / env_rowwise: the env's `compute_terminated` on flat goals (`terminated`; row by
      row when it is not vectorised, `goal_functions.rowwise`);
    - success: the goal is reached (`reached`; declared `terminate_on_success`);
    - stored: a new goal never ends an episode (real goals keep their stored flag);
    - detect: `stored` until rollouts show that episodes end whenever they succeed, then
      `success` (an env that ends episodes on success but has no `compute_terminated`).

    Under every mode a stored end at an unsuccessful step (a crash, a fall) stays terminal:
    only the part of the stored flag that success explains belongs to the old goal
    (Stable-Baselines3 keeps the stored flag too). `termination.rule_for_env` builds the
    rule start-up decided."""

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

    def added(self, storage: EpisodeStorage, rows: np.ndarray) -> str | None:
        """Storage just wrote episodes into `rows`: count them (detect mode learns from
        them, through the sampler); a message when the rule in force changes."""
        return self.observe(storage.terminated[rows], storage.success[rows], storage.length[rows])

    def state_dict(self) -> dict[str, Any]:
        return dict(self.counts)

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.counts.update({k: int(v) for k, v in state.items()})


def terminated_at(
    termination: Termination,
    storage: EpisodeStorage,
    episode: np.ndarray,
    step: np.ndarray,
    next_achieved: np.ndarray,
    goal: np.ndarray,
    relabeled: np.ndarray,
) -> np.ndarray:
    """[N] whether reaching `next_achieved` after (episode, step) [N] ends it for `goal`,
    from the step's stored flag and success under the real goal."""
    stored = storage.terminated[episode, step]
    success = storage.success[episode, step] > 0.5
    done = termination(next_achieved, goal, stored, relabeled, success)
    return np.asarray(done, np.bool_).reshape(stored.shape)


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
    compute_terminated in its own format (`goal_functions.on_flat_goals`)."""
    fn = getattr(env.unwrapped, "compute_terminated", None)
    if fn is None:
        return TerminationRule(info.termination, None, env.reached)
    batch_fn = rowwise(fn) if info.termination == "env_rowwise" else fn
    return TerminationRule(info.termination, on_flat_goals(env, batch_fn), env.reached)

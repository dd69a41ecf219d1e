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
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hindsight.envs.checks import GoalEnvInfo
from hindsight.envs.goal_env import FlatGoalEnv
from hindsight.envs.probes import rowwise


class TerminationRule:
    def __init__(self, env: FlatGoalEnv, info: GoalEnvInfo) -> None:
        self.mode = info.termination
        self.env = env
        fn = getattr(env.unwrapped, "compute_terminated", None)
        self._env_fn = rowwise(fn) if self.mode == "env_rowwise" and fn is not None else fn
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
            env_goals = self.env.env_goals
            done = np.asarray(
                self._env_fn(env_goals(next_achieved), env_goals(goal), {}),  # type: ignore[misc]
                np.bool_,
            )
            if done.ndim == 0:  # a continuing task's constant answer (Fetch returns False)
                return np.full(stored.shape, bool(done))
            return done.reshape(stored.shape)
        if mode == "success":
            return self.env.reached(next_achieved, goal)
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

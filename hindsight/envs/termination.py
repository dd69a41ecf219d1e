"""How replay decides `terminated` for a sampled transition and its (maybe new) goal.

A relabeled transition must never inherit the terminal flag of the goal it had: whether it
ends the episode depends on the new goal. `GoalEnvInfo.termination` says which rule applies:

- env / env_rowwise: the env's `compute_terminated` (row by row when it is not vectorised);
- success: terminated = the new goal is reached (declared `terminate_on_success`);
- stored: the stored flag for the real goal; relabeled transitions never terminate;
- detect: `stored` until rollouts show that episodes end exactly when successful, then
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
        on_success = c["success_end"] > 0 and c["other_end"] == 0 and c["success_go_on"] == 0
        return "success" if on_success else "stored"

    def __call__(
        self,
        next_achieved: np.ndarray,
        goal: np.ndarray,
        stored: np.ndarray,
        relabeled: np.ndarray,
    ) -> np.ndarray:
        """terminated [B] for flat goals [B, goal_dim]; `stored` is the real goal's flag."""
        mode = self.active
        if mode in ("env", "env_rowwise"):
            codec = self.env.codecs["achieved_goal"]
            done = np.asarray(
                self._env_fn(codec.decode(next_achieved), codec.decode(goal), {}),  # type: ignore[misc]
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
                "termination detected from rollouts: episodes end exactly on success, so "
                "relabeled transitions now terminate when they reach their goal"
            )
        return "termination detected from rollouts: episodes do not end exactly on success"

    def state_dict(self) -> dict[str, Any]:
        return dict(self.counts)

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.counts.update({k: int(v) for k, v in state.items()})

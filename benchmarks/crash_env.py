"""A goal env whose `compute_reward` leaves out a term of its step reward: a crash penalty.

A point moves in the square [-1, 1]^2 toward a goal; the step reward, which `compute_reward`
computes, is 0 within the tolerance of the goal and else -(1 + distance): dense, and a cost
for every step away from the goal. Touching the square's edge crashes: the episode ends and
`step()` adds a penalty that `compute_reward` knows nothing of. A learner trained on
recomputed rewards alone sees a crash as the end of all further costs, so from a start near
the edge, where every episode starts, crashing looks best; with the penalty it is far worse
than walking to the goal. The reward check names this env's
difference, and `reward.residual` decides what the learner makes of it
(`benchmarks.residual` measures the options on it).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np


class CrashPointEnv(gym.Env):
    """The start lies `margin` (uniform in [0.05, 0.15]) inside a random edge, the goal uniform
    in [-spread, spread]^2; an action in [-1, 1]^2 moves the point by `step_size * action`;
    success within `tolerance` of the goal; reaching |x| or |y| >= 1 crashes (terminated,
    `crash_penalty` subtracted from that step's reward). Horizon 50."""

    metadata: dict[str, Any] = {"render_modes": []}
    max_episode_steps = 50

    def __init__(
        self,
        step_size: float = 0.05,
        tolerance: float = 0.05,
        spread: float = 0.6,
        crash_penalty: float = 60.0,
    ) -> None:
        box = gym.spaces.Box(-1.0, 1.0, (2,), np.float64)
        self.observation_space = gym.spaces.Dict(
            {"observation": box, "achieved_goal": box, "desired_goal": box}
        )
        self.action_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.step_size, self.tolerance, self.spread = step_size, tolerance, spread
        self.crash_penalty = crash_penalty
        self.pos = np.zeros(2)
        self.goal = np.zeros(2)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        along = self.np_random.uniform(-0.9, 0.9)
        inside = 1.0 - self.np_random.uniform(0.05, 0.15)
        axis, sign = self.np_random.integers(2), self.np_random.choice([-1.0, 1.0])
        self.pos = (
            np.array([sign * inside, along]) if axis == 0 else np.array([along, sign * inside])
        )
        self.goal = self.np_random.uniform(-self.spread, self.spread, 2)
        return self._obs(), self._info(crashed=False)

    def step(self, action: Any):
        move = np.clip(np.asarray(action, np.float64), -1.0, 1.0) * self.step_size
        self.pos = np.clip(self.pos + move, -1.0, 1.0)
        crashed = bool(np.abs(self.pos).max() >= 1.0)
        reward = float(self.compute_reward(self.pos, self.goal, {}))
        if crashed:
            reward -= self.crash_penalty
        return self._obs(), reward, crashed, False, self._info(crashed)

    def compute_reward(self, achieved_goal: Any, desired_goal: Any, info: Any) -> np.ndarray:
        """0 within the tolerance, else -(1 + distance) (vectorised); no crash penalty."""
        distance = np.linalg.norm(np.asarray(achieved_goal) - np.asarray(desired_goal), axis=-1)
        return np.where(distance <= self.tolerance, 0.0, -1.0 - distance)

    def _info(self, crashed: bool) -> dict[str, float]:
        reached = bool(np.linalg.norm(self.pos - self.goal) <= self.tolerance)
        return {"is_success": float(reached and not crashed), "crashed": float(crashed)}

    def _obs(self) -> dict[str, np.ndarray]:
        return {
            "observation": self.pos.copy(),
            "achieved_goal": self.pos.copy(),
            "desired_goal": self.goal.copy(),
        }

"""A goal env as a new user writes one by hand: a point in the plane moves toward a goal.

It speaks the way hand-written envs often do, unlike the Fetch tasks: 0/1 rewards,
`info["success"]` (not `is_success`), float64 Boxes and no time limit (give `--horizon`).
The benchmark suite (`benchmarks.goal_envs`) trains it with the defaults; the compatibility
tests copy this file into a folder as `myenv.py` and train it from there.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np


class PointGoalEnv(gym.Env):
    """pos in [-1, 1]^2; an action in [-1, 1]^2 moves it by `step_size * action`; success
    within `tolerance` of the goal. Start and goal are uniform over the square."""

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(
        self, step_size: float = 0.1, tolerance: float = 0.1, reward: str = "binary"
    ) -> None:
        box = gym.spaces.Box(-1.0, 1.0, (2,), np.float64)
        self.observation_space = gym.spaces.Dict(
            {"observation": box, "achieved_goal": box, "desired_goal": box}
        )
        self.action_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float64)
        self.step_size, self.tolerance, self.reward = step_size, tolerance, reward
        self.pos = np.zeros(2)
        self.goal = np.zeros(2)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.pos = self.np_random.uniform(-1.0, 1.0, 2)
        self.goal = self.np_random.uniform(-1.0, 1.0, 2)
        return self._obs(), {"success": float(self._reached(self.pos, self.goal))}

    def step(self, action: Any):
        move = np.clip(np.asarray(action, np.float64), -1.0, 1.0) * self.step_size
        self.pos = np.clip(self.pos + move, -1.0, 1.0)
        reward = float(self.compute_reward(self.pos, self.goal, {}))
        return (
            self._obs(),
            reward,
            False,
            False,
            {"success": float(self._reached(self.pos, self.goal))},
        )

    def compute_reward(self, achieved_goal: Any, desired_goal: Any, info: Any) -> np.ndarray:
        """1 within the tolerance, else 0 (binary); or 0 / -1 (sparse). Vectorised."""
        reached = self._reached(np.asarray(achieved_goal), np.asarray(desired_goal))
        value = reached.astype(np.float64)
        return value if self.reward == "binary" else value - 1.0

    def _reached(self, achieved: np.ndarray, desired: np.ndarray) -> np.ndarray:
        return np.linalg.norm(achieved - desired, axis=-1) <= self.tolerance

    def _obs(self) -> dict[str, np.ndarray]:
        return {
            "observation": self.pos.copy(),
            "achieved_goal": self.pos.copy(),
            "desired_goal": self.goal.copy(),
        }

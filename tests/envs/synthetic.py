"""A tiny goal task in every variant a user's env may come in.

A point on a line of 6 cells moves left, stays or moves right (Discrete(3)); start and goal
are drawn uniformly. What varies is how the env speaks: its reward convention, its success
key, its termination rule and time limit, and the spaces of its observations and goals.
`compute_reward` and `compute_terminated` decode goals strictly from the env's own format and
raise on anything else, so a test fails if the tool hands them its flat float vectors.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

CELLS = 6
"""Positions 0..5; 2 x 3 when laid out as a grid (MultiDiscrete([2, 3]), grid Boxes)."""


class Encoding:
    """Position [...] <-> the env's own format of one observation entry."""

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self.space = SPACES[kind]()

    def encode(self, pos: np.ndarray) -> np.ndarray:
        pos = np.asarray(pos, np.int64)
        k = self.kind
        if k in ("box32", "box64", "int"):
            return pos[..., None].astype(self.space.dtype)
        if k == "discrete":
            return pos + 10  # Discrete(6, start=10)
        if k == "multidiscrete":
            return np.stack([pos // 3, pos % 3], -1)
        if k == "multibinary":
            return ((pos[..., None] >> np.arange(3)) & 1).astype(np.int8)
        if k in ("grid", "multibinary2d"):
            grid = np.eye(CELLS, dtype=self.space.dtype)[pos]
            return grid.reshape(*pos.shape, 2, 3)
        raise ValueError(k)

    def decode(self, x: Any) -> np.ndarray:
        """The position of values in this format; AssertionError for any other format."""
        x = np.asarray(x)
        shape = self.space.shape
        assert shape is not None
        assert x.dtype == self.space.dtype, f"{self.kind} goal with dtype {x.dtype}"
        assert x.shape[x.ndim - len(shape) :] == shape, f"{self.kind} goal of shape {x.shape}"
        k = self.kind
        if k in ("box32", "box64", "int"):
            return np.rint(x[..., 0]).astype(np.int64)
        if k == "discrete":
            return x.astype(np.int64) - 10
        if k == "multidiscrete":
            return 3 * x[..., 0].astype(np.int64) + x[..., 1]
        if k == "multibinary":
            return (x.astype(np.int64) << np.arange(3)).sum(-1)
        flat = x.reshape(*x.shape[:-2], CELLS)
        return np.argmax(flat, -1)


SPACES: dict[str, Callable[[], gym.spaces.Space[Any]]] = {
    "box32": lambda: gym.spaces.Box(0.0, CELLS - 1.0, (1,), np.float32),
    "box64": lambda: gym.spaces.Box(0.0, CELLS - 1.0, (1,), np.float64),
    "int": lambda: gym.spaces.Box(0, CELLS - 1, (1,), np.int64),
    "grid": lambda: gym.spaces.Box(0.0, 1.0, (2, 3), np.float64),
    "discrete": lambda: gym.spaces.Discrete(CELLS, start=10),
    "multidiscrete": lambda: gym.spaces.MultiDiscrete([2, 3]),
    "multibinary": lambda: gym.spaces.MultiBinary(3),
    "multibinary2d": lambda: gym.spaces.MultiBinary([2, 3]),
    "image": lambda: gym.spaces.Box(0, 255, (8, 8, 3), np.uint8),
}


class LineGoalEnv(gym.Env):
    """Reach the goal cell and be there at the end (or end the episode on reaching it).

    reward: "sparse" (-1/0), "binary" (0/1) or "shaped" (minus the distance in cells).
    success_key: "is_success", "success" or None (success only through the reward).
    terminated_fn: None, "vector" or "scalar" (a norm over the whole batch: not vectorised).
    terminate_on_success: reaching the goal ends the episode.
    time_limit: the env's own truncation (None: a continuing task, no limit).
    crash_cell: stepping onto this cell ends the episode unsuccessfully (a crash); goals are
    then drawn from the other cells.
    column_goals: compute_reward reads a batch of goals as SB3's BitFlippingEnv does, one row
    per goal ([B, 1] for a scalar goal space; [B] reads as one row of B values).
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        reward: str = "sparse",
        success_key: str | None = "is_success",
        terminated_fn: str | None = None,
        terminate_on_success: bool = False,
        time_limit: int | None = 6,
        obs: str = "box32",
        goal: str = "box32",
        crash_cell: int | None = None,
        column_goals: bool = False,
    ) -> None:
        self.reward_kind = reward
        self.success_key = success_key
        self.terminate_on_success = terminate_on_success
        self.time_limit = time_limit
        self.crash_cell = crash_cell
        self.column_goals = column_goals
        self.max_episode_steps = time_limit
        self.obs_enc, self.goal_enc = Encoding(obs), Encoding(goal)
        self.observation_space = gym.spaces.Dict(
            {
                "observation": self.obs_enc.space,
                "achieved_goal": self.goal_enc.space,
                "desired_goal": self.goal_enc.space,
            }
        )
        self.action_space = gym.spaces.Discrete(3)
        if terminated_fn == "vector":
            self.compute_terminated: Callable[[Any, Any, Any], np.ndarray | bool] = (
                self._terminated_vector
            )
        elif terminated_fn == "scalar":
            self.compute_terminated = self._terminated_scalar
        self.pos, self.goal, self.steps = 0, 0, 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.pos = int(self.np_random.integers(CELLS))
        self.goal = int(self.np_random.integers(CELLS))
        if self.crash_cell is not None:
            others = [c for c in range(CELLS) if c != self.crash_cell]
            self.pos = others[int(self.np_random.integers(len(others)))]
            self.goal = others[int(self.np_random.integers(len(others)))]
        self.steps = 0
        return self._obs(), {}

    def step(self, action: Any):
        self.pos = int(np.clip(self.pos + int(action) - 1, 0, CELLS - 1))
        self.steps += 1
        obs = self._obs()
        reward = float(
            np.asarray(self.compute_reward(obs["achieved_goal"], obs["desired_goal"], {})).reshape(
                ()
            )
        )
        success = self.pos == self.goal
        crashed = self.pos == self.crash_cell
        terminated = (success and self.terminate_on_success) or crashed
        truncated = self.time_limit is not None and self.steps >= self.time_limit
        info = {self.success_key: float(success)} if self.success_key else {}
        return obs, reward, terminated, truncated and not terminated, info

    def compute_reward(self, achieved_goal: Any, desired_goal: Any, info: Any) -> np.ndarray:
        if self.column_goals:  # SB3 reads a batch as rows: [B] is one row of B goals
            achieved_goal, desired_goal = sb3_rows(achieved_goal), sb3_rows(desired_goal)
        distance = np.abs(self.goal_enc.decode(achieved_goal) - self.goal_enc.decode(desired_goal))
        if self.column_goals:
            distance = distance.max(axis=-1)  # one value per row, as SB3's norm(axis=-1)
        if self.reward_kind == "shaped":
            return -distance.astype(np.float32)
        reached = (distance == 0).astype(np.float32)
        return reached if self.reward_kind == "binary" else reached - 1.0

    def _terminated_vector(self, achieved_goal: Any, desired_goal: Any, info: Any) -> np.ndarray:
        same = self.goal_enc.decode(achieved_goal) == self.goal_enc.decode(desired_goal)
        return same & self.terminate_on_success

    def _terminated_scalar(self, achieved_goal: Any, desired_goal: Any, info: Any) -> bool:
        # The classic mistake: a norm over the whole batch instead of per row.
        gap = self.goal_enc.decode(achieved_goal) - self.goal_enc.decode(desired_goal)
        return bool(np.linalg.norm(gap) == 0) and self.terminate_on_success

    def _obs(self) -> dict[str, np.ndarray]:
        return {
            "observation": self.obs_enc.encode(np.asarray(self.pos)),
            "achieved_goal": self.goal_enc.encode(np.asarray(self.pos)),
            "desired_goal": self.goal_enc.encode(np.asarray(self.goal)),
        }


def sb3_rows(x: Any) -> np.ndarray:
    """Stable-Baselines3 BitFlippingEnv's batch rule: shape[0] rows if ndim > 1, else one."""
    x = np.asarray(x)
    return x.reshape(x.shape[0] if x.ndim > 1 else 1, -1)

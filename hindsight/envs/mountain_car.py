"""MountainCar as a goal env (seed 000's experiment), built with `GoalAdapter`.

`MountainCarGoal-v0` (3 discrete actions, T = 200) and `MountainCarContinuousGoal-v0` (1-D Box
action, T = 999). The achieved goal is the car's position, or (position, velocity) with
`goal_velocity=True`; success is MountainCar's own rule, position >= goal position (and
velocity >= goal velocity), so the default goal reproduces the original task with a sparse
-1/0 reward. `goal_range=[low, high]` samples the goal position per episode (multi-goal mode).
"""

from __future__ import annotations

from collections.abc import Sequence
from numbers import Real
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.classic_control.continuous_mountain_car import Continuous_MountainCarEnv
from gymnasium.envs.classic_control.mountain_car import MountainCarEnv

from hindsight.envs.goal_adapter import GoalAdapter, at_least


def mountain_car_goal(
    continuous: bool = False,
    goal_position: float | None = None,
    goal_range: Sequence[float] | None = None,
    goal_velocity: bool = False,
    tolerance: float = 0.0,
    terminate_on_success: bool = True,
) -> GoalAdapter:
    """The adapter around a raw MountainCar (the registered id adds the time limit)."""
    check_kwargs(
        "MountainCarGoal",
        numbers={"goal_position": goal_position, "tolerance": tolerance},
        flags={"goal_velocity": goal_velocity, "terminate_on_success": terminate_on_success},
    )
    if tolerance < 0:
        raise ValueError(f"MountainCarGoal tolerance must be >= 0 (got {tolerance})")
    inner: MountainCarEnv | Continuous_MountainCarEnv = (
        Continuous_MountainCarEnv() if continuous else MountainCarEnv()
    )
    default = float(inner.goal_position if goal_position is None else goal_position)
    low, high = _goal_bounds(inner, goal_range, default)
    dims = 2 if goal_velocity else 1
    box_low = np.array([inner.min_position, -inner.max_speed][:dims], np.float32)
    box_high = np.array([inner.max_position, inner.max_speed][:dims], np.float32)
    target_velocity = float(inner.goal_velocity)

    def sample_goal(rng: np.random.Generator) -> np.ndarray:
        position = default if low == high else rng.uniform(low, high)
        return np.array([position, target_velocity][:dims], np.float32)

    def achieved_goal(obs: np.ndarray) -> np.ndarray:
        return obs[..., :dims]

    return GoalAdapter(
        inner,
        achieved_goal=achieved_goal,
        sample_goal=sample_goal,
        goal_space=gym.spaces.Box(box_low, box_high, (dims,), np.float32),
        success=at_least(tolerance),
        terminate_on_success=terminate_on_success,
        # The raw env stops at its own goal position; ours may differ, and the physics can
        # simply go on, so only the goal (and the time limit) end an episode.
        env_terminates=False,
    )


def mountain_car_continuous_goal(
    goal_position: float | None = None,
    goal_range: Sequence[float] | None = None,
    goal_velocity: bool = False,
    tolerance: float = 0.0,
    terminate_on_success: bool = True,
) -> GoalAdapter:
    return mountain_car_goal(
        True, goal_position, goal_range, goal_velocity, tolerance, terminate_on_success
    )


def check_kwargs(env: str, numbers: dict[str, Any], flags: dict[str, Any]) -> None:
    """Env arguments of the wrong type are refused here, not silently converted (a config
    that says 4.5 must not build a 4)."""
    for name, value in numbers.items():
        if value is not None and (isinstance(value, bool) or not isinstance(value, Real)):
            raise ValueError(f"{env} {name} must be a number (got {value!r})")
    for name, value in flags.items():
        if not isinstance(value, (bool, np.bool_)):
            raise ValueError(f"{env} {name} must be true or false (got {value!r})")


def _goal_bounds(
    inner: MountainCarEnv | Continuous_MountainCarEnv,
    goal_range: Sequence[float] | None,
    default: float,
) -> tuple[float, float]:
    if goal_range is None:
        return default, default
    if len(goal_range) != 2 or not goal_range[0] <= goal_range[1]:
        raise ValueError(f"goal_range must be [low, high] with low <= high, got {goal_range}")
    low, high = float(goal_range[0]), float(goal_range[1])
    if low < inner.min_position or high > inner.max_position:
        raise ValueError(
            f"goal_range {goal_range} leaves the track [{inner.min_position}, "
            f"{inner.max_position}]; pick positions inside it"
        )
    return low, high

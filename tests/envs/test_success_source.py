"""Success is read where the env reports it: start-up decides from step() info (what every
step is judged by), and a run whose chosen key stops coming says so instead of reading 0."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from hindsight.envs import inspect_goal_env
from hindsight.envs.goal_env import FlatGoalEnv
from tests.envs.synthetic import LineGoalEnv


class SuccessAtResetOnly(LineGoalEnv):
    """Reports is_success in reset() info and never in step() info."""

    def __init__(self) -> None:
        super().__init__(success_key=None)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, _ = super().reset(seed=seed, options=options)
        return obs, {"is_success": 0.0}


class SuccessKeyStops(LineGoalEnv):
    """Reports is_success at its first three steps, then no longer."""

    def step(self, action: Any):
        obs, reward, terminated, truncated, info = super().step(action)
        return obs, reward, terminated, truncated, info if self.steps <= 3 else {}


def test_a_success_key_only_reset_reports_is_not_chosen():
    info = inspect_goal_env(SuccessAtResetOnly())
    assert info.success_source == "reward"  # sparse: success where compute_reward says so


def test_success_from_reward_counts_reached_goals_of_such_an_env():
    env = SuccessAtResetOnly()
    flat = FlatGoalEnv(env, "reward", inspect_goal_env(env).success_reward)
    flat.reset(seed=0)
    env.pos = env.goal  # on the goal: one step that stays there succeeds
    assert flat.step(1)[-1]["is_success"] == 1.0


def test_a_chosen_key_that_stops_coming_is_said_not_read_as_zero():
    flat = FlatGoalEnv(SuccessKeyStops(time_limit=None), "is_success")
    flat.reset(seed=0)
    for _ in range(3):
        assert "is_success" in flat.step(np.int64(1))[-1]
    with pytest.raises(ValueError, match=r"no longer reports info\['is_success'\]"):
        flat.step(np.int64(1))

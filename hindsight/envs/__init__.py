"""Environments: construction from ids or entry points, goal-env checks and flat encodings."""

from hindsight.envs.checks import (
    EnvSpecError,
    GoalEnvInfo,
    horizon_of,
    inspect_goal_env,
    time_limit,
)
from hindsight.envs.goal_adapter import GoalAdapter, at_least, within_distance
from hindsight.envs.goal_env import FlatGoalEnv
from hindsight.envs.make import make_env, make_vector_env

__all__ = [
    "EnvSpecError",
    "FlatGoalEnv",
    "GoalAdapter",
    "GoalEnvInfo",
    "at_least",
    "horizon_of",
    "inspect_goal_env",
    "make_env",
    "make_vector_env",
    "time_limit",
    "within_distance",
]

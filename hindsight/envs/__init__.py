"""Environments: construction from ids or entry points, and goal-env checks."""

from hindsight.envs.checks import EnvSpecError, GoalEnvInfo, inspect_goal_env
from hindsight.envs.goal_adapter import GoalAdapter, at_least, within_distance
from hindsight.envs.make import make_env, make_vector_env

__all__ = [
    "EnvSpecError",
    "GoalAdapter",
    "GoalEnvInfo",
    "at_least",
    "inspect_goal_env",
    "make_env",
    "make_vector_env",
    "within_distance",
]

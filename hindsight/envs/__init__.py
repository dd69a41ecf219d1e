"""Environments: construction from ids or entry points, and goal-env checks."""

from hindsight.envs.checks import EnvSpecError, GoalEnvInfo, inspect_goal_env
from hindsight.envs.make import make_env, make_vector_env

__all__ = ["EnvSpecError", "GoalEnvInfo", "inspect_goal_env", "make_env", "make_vector_env"]

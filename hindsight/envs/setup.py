"""Open the env of a run: start-up checks, then the flat goal env replay computes rewards with."""

from __future__ import annotations

from hindsight.config import TrainConfig
from hindsight.envs.checks import GoalEnvInfo, inspect_goal_env
from hindsight.envs.goal_env import FlatGoalEnv
from hindsight.envs.make import make_env


def open_goal_env(config: TrainConfig) -> tuple[GoalEnvInfo, FlatGoalEnv]:
    """(what start-up found, one `FlatGoalEnv` whose compute_reward replay calls).

    `GoalEnvInfo.reward_range` is the env's own reward range; a reward that replay replaces
    or adds to (`config.reward`) has its range from `replay.rewards.trained_reward_range`."""
    probe = make_env(config.env_id, config.env_kwargs)
    info = inspect_goal_env(probe, config.horizon, config.reward_range, config.terminate_on_success)
    return info, FlatGoalEnv(probe, info.success_source, info.success_reward, info.goal_layout)

"""Open the env of a run: start-up checks, with the sampler's reward range folded in."""

from __future__ import annotations

import dataclasses

from hindsight.config import TrainConfig
from hindsight.envs.checks import GoalEnvInfo, inspect_goal_env
from hindsight.envs.goal_env import FlatGoalEnv
from hindsight.envs.make import make_env
from hindsight.replay.rewards import sample_reward_range


def open_goal_env(config: TrainConfig) -> tuple[GoalEnvInfo, FlatGoalEnv]:
    """(what start-up found, one `FlatGoalEnv` whose compute_reward replay calls).

    `GoalEnvInfo.reward_range` is the range of the rewards the learner is trained on: the
    env's, or the shaped reward of `config.reward`, plus its count bonus."""
    probe = make_env(config.env_id, config.env_kwargs)
    info = inspect_goal_env(probe, config.horizon, config.reward_range, config.terminate_on_success)
    low_high, note = sample_reward_range(config.reward, info.reward_range, info.goal_diameter)
    if config.reward.kind != "env" or config.reward.count_bonus > 0:
        info = dataclasses.replace(info, reward_range=low_high, reward_note=note)
    return info, FlatGoalEnv(probe, info.success_source, info.success_reward, info.goal_layout)

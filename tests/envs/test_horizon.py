"""The horizon T an env sets by itself: its registered time limit, an attribute, or an error."""

from __future__ import annotations

import gymnasium as gym
import pytest

from hindsight.envs import EnvSpecError, horizon_of, make_env, time_limit
from tests.envs.synthetic import LineGoalEnv


def test_a_registered_time_limit_is_the_horizon():
    env = make_env("MountainCarGoal-v0")  # registered with max_episode_steps=200
    assert time_limit(env) == horizon_of(env) == 200


def test_a_registered_limit_wins_over_the_attribute():
    env = LineGoalEnv(time_limit=7)
    env.spec = gym.envs.registration.EnvSpec("Line-v0", max_episode_steps=9)
    assert time_limit(env) == 9


def test_the_unwrapped_env_attribute_counts_when_nothing_is_registered():
    assert time_limit(LineGoalEnv(time_limit=7)) == horizon_of(LineGoalEnv(time_limit=7)) == 7


def test_an_env_without_a_limit_has_no_horizon_and_says_how_to_give_one():
    env = LineGoalEnv(time_limit=None)
    assert time_limit(env) is None
    with pytest.raises(EnvSpecError, match=r"no time limit.*--horizon T"):
        horizon_of(env)

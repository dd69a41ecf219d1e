"""ReacherGoal-v0: Reacher-v5 with the fingertip as achieved goal, the target as desired goal,
success within 0.02 and the sparse -1/0 reward of compute_reward."""

from __future__ import annotations

from typing import cast

import numpy as np
import pytest
from gymnasium.envs.mujoco.reacher_v5 import ReacherEnv

from hindsight.envs import inspect_goal_env, make_env
from hindsight.envs.goal_adapter import GoalAdapter
from hindsight.envs.reacher import GoalFreeObservation, reacher_goal


def test_achieved_goal_is_the_fingertip_and_desired_goal_the_target():
    env = make_env("ReacherGoal-v0")
    obs, _ = env.reset(seed=3)
    adapter = cast(GoalAdapter, env.unwrapped)
    reacher = cast(ReacherEnv, adapter.env.unwrapped)  # the raw Reacher-v5 inside the adapter
    for _ in range(5):
        obs, *_ = env.step(env.action_space.sample())
        tip = reacher.get_body_com("fingertip")[:2]
        np.testing.assert_allclose(obs["achieved_goal"], tip, atol=1e-6)
        np.testing.assert_allclose(
            obs["desired_goal"], reacher.get_body_com("target")[:2], atol=1e-6
        )
        np.testing.assert_allclose(obs["observation"][6:], tip, atol=1e-6)


def test_the_observation_does_not_give_the_target_away():
    """Two resets with the same arm start but different targets: same observation."""
    env = reacher_goal()
    obs_a, _ = env.reset(seed=0)
    reacher = cast(ReacherEnv, env.env.unwrapped)
    qpos, qvel = reacher.data.qpos.copy(), reacher.data.qvel.copy()
    qpos[2:] = [-0.1, 0.15]  # move only the target
    reacher.set_state(qpos, qvel)
    moved = cast(GoalFreeObservation, env.env).observation(reacher._get_obs())
    np.testing.assert_allclose(moved, obs_a["observation"], atol=1e-6)
    assert obs_a["observation"].shape == (8,)


@pytest.mark.parametrize(
    ("distance", "reward"), [(0.0, 0.0), (0.019, 0.0), (0.021, -1.0), (0.3, -1.0)]
)
def test_reward_is_zero_within_2_cm_and_minus_one_beyond(distance, reward):
    env = reacher_goal()
    goal = np.array([[0.1, -0.05]], np.float32)
    achieved = goal + np.array([[distance, 0.0]], np.float32)
    assert env.compute_reward(achieved, goal, {}).tolist() == [reward]


def test_step_reward_and_success_agree_with_compute_reward():
    env = make_env("ReacherGoal-v0")
    obs, _ = env.reset(seed=1)
    for _ in range(50):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        expected = cast(GoalAdapter, env.unwrapped).compute_reward(
            obs["achieved_goal"], obs["desired_goal"], info
        )
        assert reward == expected
        assert info["is_success"] == float(reward == 0.0)
        assert not terminated  # only the time limit ends an episode
    assert truncated


def test_the_registered_id_is_a_goal_env_with_a_50_step_horizon_and_sparse_rewards():
    info = inspect_goal_env(make_env("ReacherGoal-v0"), None)
    assert (info.obs_dim, info.goal_dim, info.action_dim, info.horizon) == (8, 2, 2, 50)
    assert info.reward_range == (-1.0, 0.0)
    with pytest.raises(ValueError, match="tolerance must be > 0"):
        reacher_goal(tolerance=0.0)

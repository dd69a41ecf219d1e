"""BitFlipping-v0 is the paper's task (section 3.1): random start, random goal, n actions, T = n."""

from __future__ import annotations

from typing import cast

import gymnasium as gym
import numpy as np
import pytest

from hindsight.envs import inspect_goal_env, make_env
from hindsight.envs.bitflip import BitFlippingEnv


def test_registered_with_n_bit_spaces_n_actions_and_horizon_n():
    env = make_env("BitFlipping-v0", {"n_bits": 7})
    info = inspect_goal_env(env)
    assert (info.obs_dim, info.goal_dim, info.horizon, info.discrete_actions) == (7, 7, 7, 7)
    assert isinstance(env.action_space, gym.spaces.Discrete) and env.action_space.n == 7
    spaces = cast(gym.spaces.Dict, env.observation_space)
    for key in ("observation", "achieved_goal", "desired_goal"):
        space = cast(gym.spaces.Box, spaces[key])
        assert space.shape == (7,) and space.low.min() == 0.0 and space.high.max() == 1.0


def test_vectorised_reward_equals_the_scalar_definition(rng):
    env = BitFlippingEnv(n_bits=6)
    achieved = rng.integers(0, 2, size=(200, 6)).astype(np.float32)
    desired = rng.integers(0, 2, size=(200, 6)).astype(np.float32)
    desired[::3] = achieved[::3]  # make a third of the rows successes
    batch = env.compute_reward(achieved, desired, {})
    scalar = [0.0 if np.array_equal(a, d) else -1.0 for a, d in zip(achieved, desired, strict=True)]
    assert batch.shape == (200,)
    np.testing.assert_array_equal(batch, scalar)
    assert (batch == 0).sum() >= 200 // 3
    # Leading batch dimensions of any rank are fine (the sampler passes [B, n]).
    nested = env.compute_reward(achieved.reshape(10, 20, 6), desired.reshape(10, 20, 6), {})
    np.testing.assert_array_equal(nested.reshape(200), batch)


def test_goal_and_start_are_random_each_episode_not_all_ones():
    env = make_env("BitFlipping-v0", {"n_bits": 12})
    obs, _ = env.reset(seed=3)
    goals, starts = [obs["desired_goal"]], [obs["observation"]]
    for _ in range(49):
        obs, _ = env.reset()
        goals.append(obs["desired_goal"])
        starts.append(obs["observation"])
    goals_arr, starts_arr = np.array(goals), np.array(starts)
    assert len({g.tobytes() for g in goals_arr}) > 45
    assert len({s.tobytes() for s in starts_arr}) > 45
    assert not np.all(goals_arr == 1.0)  # SB3's BitFlippingEnv would always target all ones
    assert 0.35 < goals_arr.mean() < 0.65
    again, _ = make_env("BitFlipping-v0", {"n_bits": 12}).reset(seed=3)
    np.testing.assert_array_equal(again["observation"], starts_arr[0])  # seeded resets repeat
    np.testing.assert_array_equal(again["desired_goal"], goals_arr[0])


def test_an_episode_without_success_lasts_exactly_n_steps():
    env = BitFlippingEnv(n_bits=5, terminate_on_success=False)
    env.reset(seed=0)
    flags = [env.step(t % 5)[3] for t in range(5)]
    assert flags == [False, False, False, False, True]


def test_each_action_flips_one_bit_and_reaching_the_goal_ends_the_episode():
    env = BitFlippingEnv(n_bits=4)
    obs, _ = env.reset(seed=1)
    state, goal = obs["observation"].copy(), obs["desired_goal"]
    wrong = np.flatnonzero(state != goal)
    assert wrong.size > 0  # this seed draws a goal away from the start
    for i, bit in enumerate(wrong):
        obs, reward, terminated, truncated, info = env.step(np.int64(bit))
        assert np.sum(obs["observation"] != state) == 1
        state = obs["observation"].copy()
        last = i == wrong.size - 1
        assert reward == (0.0 if last else -1.0)
        assert terminated == last and not truncated
        assert info["is_success"] == float(last)
    np.testing.assert_array_equal(obs["achieved_goal"], goal)


def test_compute_terminated_follows_success_only_when_episodes_end_on_success():
    bits = np.array([[0, 1, 1], [1, 1, 1]], np.float32)
    goal = np.array([[0, 1, 1], [0, 1, 1]], np.float32)
    np.testing.assert_array_equal(
        BitFlippingEnv(3).compute_terminated(bits, goal, {}), [True, False]
    )
    np.testing.assert_array_equal(
        BitFlippingEnv(3, terminate_on_success=False).compute_terminated(bits, goal, {}),
        [False, False],
    )


def test_random_policy_rarely_solves_ten_bits():
    """So a learnt success rate of 0.9 means something."""
    env = BitFlippingEnv(n_bits=10)
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    wins = 0
    for _ in range(300):
        env.reset()
        for _ in range(10):
            _, _, terminated, truncated, info = env.step(rng.integers(10))
            if terminated or truncated:
                break
        wins += int(info["is_success"])
    assert wins / 300 < 0.05


def test_bad_arguments_fail_with_the_fix():
    with pytest.raises(ValueError, match="n_bits must be >= 1"):
        BitFlippingEnv(0)
    env = BitFlippingEnv(3)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="3 actions"):
        env.step(3)

"""Cached joint reads change a robot env's speed, never what it observes."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from hindsight.envs import make_env
from hindsight.envs.robot_obs import CachedJointReads, cache_joint_reads

pytest.importorskip("gymnasium_robotics")


def _stock(env_id: str):
    """The env as gymnasium-robotics builds it, with the library's own joint reads back."""
    env = make_env(env_id)
    raw: Any = env.unwrapped  # a gymnasium-robotics MujocoRobotEnv, untyped
    utils = raw._utils
    assert isinstance(utils, CachedJointReads)
    raw._utils = utils._utils
    return env


@pytest.mark.parametrize(
    "env_id", ["FetchReach-v4", "FetchPush-v4", "FetchSlide-v4", "FetchPickAndPlace-v4"]
)
def test_every_observation_equals_the_stock_envs_exactly(env_id):
    cached, stock = make_env(env_id), _stock(env_id)
    assert cached.action_space.shape is not None
    actions = np.random.default_rng(0).uniform(-1, 1, (120, *cached.action_space.shape))
    for t, action in enumerate(actions):
        if t % 40 == 0:  # three episodes, each from its own reset
            pairs = [cached.reset(seed=t), stock.reset(seed=t)]
        else:
            pairs = [cached.step(action)[0::4], stock.step(action)[0::4]]
        (obs_a, info_a), (obs_b, info_b) = pairs
        assert info_a == info_b
        for key in obs_b:
            assert obs_a[key].dtype == obs_b[key].dtype
            np.testing.assert_array_equal(obs_a[key], obs_b[key], err_msg=f"{key} at step {t}")


def test_robot_get_obs_matches_the_library_with_the_same_shapes():
    env = make_env("FetchPush-v4")
    env.reset(seed=3)
    env.step(env.action_space.sample())
    raw: Any = env.unwrapped  # a gymnasium-robotics MujocoRobotEnv, untyped
    fast = raw._utils.robot_get_obs(raw.model, raw.data, raw._model_names.joint_names)
    slow = raw._utils._utils.robot_get_obs(raw.model, raw.data, raw._model_names.joint_names)
    for a, b in zip(fast, slow, strict=True):
        assert a.shape == b.shape == (15,)
        np.testing.assert_array_equal(a, b)
    # Other joint lists (not the env's own) go to the library unchanged.
    names = ("robot0:l_gripper_finger_joint",)
    np.testing.assert_array_equal(
        raw._utils.robot_get_obs(raw.model, raw.data, names)[0],
        raw._utils._utils.robot_get_obs(raw.model, raw.data, names)[0],
    )


def test_envs_outside_gymnasium_robotics_are_left_alone():
    env = make_env("BitFlipping-v0")
    assert not cache_joint_reads(env.unwrapped)
    assert not hasattr(env.unwrapped, "_utils")


def test_the_cached_reads_copy_without_endless_lookups():
    import copy

    env = make_env("FetchPush-v4")
    env.reset(seed=5)
    raw: Any = env.unwrapped  # a gymnasium-robotics MujocoRobotEnv, untyped
    twin = copy.copy(raw._utils)  # copy asks the bare new object for __setstate__ first
    names = raw._model_names.joint_names
    assert twin._model is raw.model and twin._qpos is not None  # still the fast path
    for a, b in zip(
        twin.robot_get_obs(raw.model, raw.data, names),
        raw._utils._utils.robot_get_obs(raw.model, raw.data, names),
        strict=True,
    ):
        np.testing.assert_array_equal(a, b)

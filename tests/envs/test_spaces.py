"""Observation and goal spaces become flat float32 vectors that decode back exactly."""

from __future__ import annotations

import json
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from hindsight.envs.spaces import SpaceError, codec_for, space_from_spec, space_spec

SPACES: dict[str, tuple[gym.spaces.Space[Any], int]] = {
    "Box float64 (2, 3)": (gym.spaces.Box(-2.0, 2.0, (2, 3), np.float64), 6),
    "Box int64 (4,)": (gym.spaces.Box(-5, 5, (4,), np.int64), 4),
    "Box float32 (3,)": (gym.spaces.Box(-1.0, 1.0, (3,), np.float32), 3),
    "MultiBinary 5": (gym.spaces.MultiBinary(5), 5),
    "MultiBinary (2, 2)": (gym.spaces.MultiBinary([2, 2]), 4),
    "Discrete 7 from 3": (gym.spaces.Discrete(7, start=3), 7),
    "MultiDiscrete [2, 4, 3]": (gym.spaces.MultiDiscrete([2, 4, 3]), 9),
    "MultiDiscrete (2, 2) from 1": (
        # gymnasium types nvec and start as list[int], yet takes nested lists for a 2-D space
        gym.spaces.MultiDiscrete([[2, 3], [4, 2]], start=[[1] * 2] * 2),  # type: ignore[list-item]
        11,
    ),
}


@pytest.mark.parametrize("name", list(SPACES))
def test_a_batch_encodes_to_flat_float32_and_decodes_to_the_env_format(name):
    space, dim = SPACES[name]
    space.seed(0)
    values = np.stack([np.asarray(space.sample()) for _ in range(32)])
    codec = codec_for(space, "desired_goal")
    flat = codec.encode(values)
    assert flat.shape == (32, dim) and flat.dtype == np.float32 and codec.dim == dim
    back = codec.decode(flat)
    assert back.dtype == values.dtype and back.shape == values.shape
    # Exact, except float64 rounded to float32: the precision replay stores.
    np.testing.assert_allclose(back, values, rtol=1e-7 if values.dtype == np.float64 else 0)
    # One value without a batch axis, as an env step returns it.
    one = codec.decode(codec.encode(values[0]))
    np.testing.assert_allclose(one, values[0], rtol=1e-7 if values.dtype == np.float64 else 0)


@pytest.mark.parametrize("name", [*SPACES, "Box float32 unbounded"])
def test_a_space_survives_its_json_spec_exactly(name):
    unbounded = gym.spaces.Box(-np.inf, np.inf, (3,), np.float32)
    space = SPACES[name][0] if name in SPACES else unbounded
    text = json.dumps(space_spec(space), allow_nan=False)  # strict JSON: no Infinity
    back = space_from_spec(json.loads(text))
    assert back == space and back.dtype == space.dtype


def test_one_hot_blocks_hold_one_per_component():
    codec = codec_for(gym.spaces.MultiDiscrete([2, 4, 3]), "achieved_goal")
    flat = codec.encode(np.array([[1, 0, 2]]))
    np.testing.assert_array_equal(flat, [[0, 1, 1, 0, 0, 0, 0, 0, 1]])


def test_a_flat_float32_box_is_stored_as_it_is():
    codec = codec_for(gym.spaces.Box(-1.0, 1.0, (3,), np.float32), "observation")
    x = np.zeros((4, 3), np.float32)
    assert codec.identity and codec.encode(x) is x


def test_images_are_refused_with_the_reason():
    with pytest.raises(SpaceError, match=r"is an image \(Box\(64, 64, 3\) uint8\); image obs"):
        codec_for(gym.spaces.Box(0, 255, (64, 64, 3), np.uint8), "observation")


def test_nested_spaces_are_refused_with_the_fix():
    nested = gym.spaces.Dict({"a": gym.spaces.Discrete(2)})
    with pytest.raises(SpaceError, match="cannot flatten; use Box, MultiBinary, Discrete or"):
        codec_for(nested, "desired_goal")

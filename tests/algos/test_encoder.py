"""Running mean/std normaliser against numpy (eps 0.01, clip +-5, raw clip +-200)."""

from __future__ import annotations

import numpy as np

from hindsight.algos.encoder import GoalInputNormalizer, RunningNormalizer
from hindsight.config import NormalizerConfig


def test_mean_and_std_match_numpy_over_several_updates(rng):
    data = rng.normal(3.0, 2.0, size=(1000, 4)) * np.array([1, 10, 0.1, 1])
    norm = RunningNormalizer(4)
    for chunk in np.array_split(data, 7):
        norm.update(chunk)
    np.testing.assert_allclose(norm.mean, data.mean(0), rtol=1e-5)
    np.testing.assert_allclose(norm.std, np.maximum(data.std(0), 0.01), rtol=1e-4)
    expected = np.clip((data - data.mean(0)) / np.maximum(data.std(0), 0.01), -5, 5)
    np.testing.assert_allclose(norm.normalize(data), expected, rtol=1e-4, atol=1e-4)


def test_std_floor_is_eps_and_outputs_are_clipped():
    norm = RunningNormalizer(1, NormalizerConfig(eps=0.01, clip=5.0))
    norm.update(np.ones((10, 1)))
    assert norm.std[0] == np.float32(0.01)
    assert norm.normalize(np.array([[2.0]]))[0, 0] == 5.0
    assert norm.normalize(np.array([[-2.0]]))[0, 0] == -5.0


def test_raw_values_are_clipped_before_statistics():
    norm = RunningNormalizer(1, NormalizerConfig(clip_obs=200.0))
    norm.update(np.array([[1e6], [-1e6]]))
    assert norm.mean[0] == 0.0
    assert norm.std[0] == np.float32(200.0)


def test_summed_stats_of_two_halves_equal_stats_of_the_whole(rng):
    data = rng.normal(size=(300, 3))
    whole, halves = RunningNormalizer(3), RunningNormalizer(3)
    whole.update(data)
    halves.merge(halves.local_stats(data[:100]) + halves.local_stats(data[100:]))
    np.testing.assert_allclose(halves.mean, whole.mean, rtol=1e-6)
    np.testing.assert_allclose(halves.std, whole.std, rtol=1e-6)


def test_goal_input_normalizer_concatenates_observation_then_goal(rng):
    norm = GoalInputNormalizer(2, 3)
    obs, goal = rng.normal(size=(50, 2)), rng.normal(5, 1, size=(50, 3))
    norm.merge(norm.local_stats(obs, goal))
    enc = norm.encode(obs, goal)
    assert enc.shape == (50, 5) and enc.dtype == np.float32
    np.testing.assert_allclose(enc.mean(0), 0.0, atol=1e-5)
    restored = GoalInputNormalizer(2, 3)
    restored.load_state_dict(norm.state_dict())
    np.testing.assert_array_equal(restored.encode(obs, goal), enc)


def test_a_restored_empty_normalizer_is_the_identity_like_a_fresh_one():
    fresh, restored = RunningNormalizer(2), RunningNormalizer(2)
    restored.update(np.full((4, 2), 3.0))
    restored.load_state_dict(fresh.state_dict())
    x = np.array([[0.5, -2.0]])
    np.testing.assert_array_equal(restored.normalize(x), fresh.normalize(x))
    np.testing.assert_array_equal(fresh.normalize(x), x.astype(np.float32))

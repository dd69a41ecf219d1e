"""Episode storage: preallocated, episode-major, FIFO overwrite."""

from __future__ import annotations

import numpy as np
import pytest

from hindsight.replay import EpisodeStorage
from tests.helpers import tagged_storage


def one_episode(storage: EpisodeStorage, value: float):
    from hindsight.types import EpisodeBatch

    T = storage.horizon
    return EpisodeBatch(
        observation=np.full((1, T + 1, 2), value, np.float32),
        achieved_goal=np.full((1, T + 1, 3), value, np.float32),
        desired_goal=np.full((1, T, 3), value, np.float32),
        action=np.full((1, T, 1), value, np.float32),
        success=np.zeros((1, T), np.float32),
        terminated=np.zeros((1, T), np.bool_),
        length=np.array([T]),
    )


def test_shapes_are_episode_major_with_t_plus_one_states():
    storage = EpisodeStorage(capacity=5, horizon=7, obs_dim=4, goal_dim=3, action_dim=2)
    assert storage.observation.shape == (5, 8, 4)
    assert storage.achieved_goal.shape == (5, 8, 3)
    assert storage.desired_goal.shape == (5, 7, 3)
    assert storage.action.shape == (5, 7, 2)
    assert storage.success.shape == storage.terminated.shape == (5, 7)


def test_fifo_overwrites_the_oldest_episode_first():
    storage = EpisodeStorage(capacity=3, horizon=4, obs_dim=2, goal_dim=3, action_dim=1)
    rows = [int(storage.add(one_episode(storage, v))[0]) for v in range(5)]
    assert rows == [0, 1, 2, 0, 1]
    assert storage.size == 3
    # Episodes 3 and 4 replaced 0 and 1; episode 2 (the oldest left) is still in row 2.
    assert storage.observation[:, 0, 0].tolist() == [3.0, 4.0, 2.0]


def test_batch_wraps_around_the_ring():
    storage = EpisodeStorage(capacity=4, horizon=2, obs_dim=2, goal_dim=3, action_dim=1)
    storage.add(one_episode(storage, 1.0))
    storage.add(one_episode(storage, 1.0))
    storage.add(one_episode(storage, 1.0))
    batch = tagged_storage([2, 2], 2)
    rows = storage.add(
        type(one_episode(storage, 0))(
            **{k: v[:2] for k, v in batch.state_dict().items() if isinstance(v, np.ndarray)}
        )
    )
    assert rows.tolist() == [3, 0]
    assert storage.size == 4 and storage.next_index == 1


def test_rejects_wrong_horizon_and_oversized_batches():
    storage = EpisodeStorage(capacity=1, horizon=3, obs_dim=2, goal_dim=3, action_dim=1)
    with pytest.raises(ValueError, match="horizon"):
        storage.add(one_episode(EpisodeStorage(1, 5, 2, 3, 1), 0.0))
    two = tagged_storage([3, 3], 3)
    from hindsight.types import EpisodeBatch

    batch = EpisodeBatch(**{k: v for k, v in two.state_dict().items() if isinstance(v, np.ndarray)})
    with pytest.raises(ValueError, match="capacity"):
        storage.add(batch)


def test_state_dict_round_trip():
    storage = tagged_storage([3, 1, 2], 3, capacity=6)
    copy = EpisodeStorage(6, 3, 2, 3, 1)
    copy.load_state_dict(storage.state_dict())
    assert copy.size == 3 and copy.num_transitions == 6
    np.testing.assert_array_equal(copy.achieved_goal, storage.achieved_goal)

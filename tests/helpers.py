"""Synthetic storage whose achieved goals name where they came from: (episode row, step)."""

from __future__ import annotations

import numpy as np

from hindsight.replay import EpisodeBatch, EpisodeStorage


def tagged_storage(lengths: list[int], horizon: int, capacity: int | None = None) -> EpisodeStorage:
    """achieved_goal[e, t] = (e, t, 0); desired_goal[e, t] = (e, -1, 1) so it is never achieved."""
    n = len(lengths)
    storage = EpisodeStorage(capacity or n, horizon, obs_dim=2, goal_dim=3, action_dim=1)
    e = np.arange(n, dtype=np.float32)[:, None]
    t = np.arange(horizon + 1, dtype=np.float32)[None, :]
    shape = (n, horizon + 1)
    achieved = np.stack([np.broadcast_to(e, shape), np.broadcast_to(t, shape), np.zeros(shape)], -1)
    desired = np.zeros((n, horizon, 3), np.float32)
    desired[..., 0] = e
    desired[..., 1] = -1.0
    desired[..., 2] = 1.0
    storage.add(
        EpisodeBatch(
            observation=achieved[..., :2].astype(np.float32),
            achieved_goal=achieved.astype(np.float32),
            desired_goal=desired,
            action=np.zeros((n, horizon, 1), np.float32),
            success=np.zeros((n, horizon), np.float32),
            terminated=np.zeros((n, horizon), np.bool_),
            length=np.asarray(lengths, np.int64),
        )
    )
    return storage


def exact_match_reward(achieved: np.ndarray, desired: np.ndarray, info: object) -> np.ndarray:
    """0 when the goal equals the achieved goal, else -1 (vectorised, like Fetch's)."""
    return -(np.linalg.norm(achieved - desired, axis=-1) > 1e-6).astype(np.float32)

"""Draws weighted by how far each episode's achieved goal moved.

In manipulation tasks most early episodes leave the object where it was: every hindsight goal
of such an episode is the object's resting place, and its transitions teach little. Episodes
where the achieved goal moved are the ones that show what changes it. Zhao & Tresp
("Energy-Based Hindsight Experience Prioritization", CoRL 2018) replay trajectories in
proportion to the object's clipped energy gain; this is the same idea with the env's own
achieved goal in place of a physics model, so it applies to any goal env unchanged.
"""

from __future__ import annotations

import numpy as np


def episode_movement(achieved_goal: np.ndarray, lengths: np.ndarray, clip: float) -> np.ndarray:
    """Sum over steps t < length of min(|ag_{t+1} - ag_t|, clip) per episode.

    `achieved_goal` is [E, T+1, G]; steps past an episode's length count nothing. Returns [E].
    """
    step = np.linalg.norm(np.diff(achieved_goal, axis=1), axis=-1)  # [E, T]
    valid = np.arange(step.shape[1])[None, :] < np.asarray(lengths)[:, None]
    return np.where(valid, np.minimum(step, clip), 0.0).sum(axis=1)


def draw_by_movement(
    movement: np.ndarray, lengths: np.ndarray, count: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """(episode rows, steps) of `count` transitions: episode e with probability
    movement[e] / sum(movement), then a uniform step of it. Uniform over episodes while
    nothing has moved yet."""
    if movement.sum() <= 0:
        ep = rng.integers(0, movement.shape[0], count)
    else:
        cdf = np.cumsum(movement)
        ep = np.searchsorted(cdf, rng.random(count) * cdf[-1], side="right")
        ep = np.minimum(ep, movement.shape[0] - 1)
    steps = (rng.random(count) * lengths[ep]).astype(np.int64)
    return ep, steps

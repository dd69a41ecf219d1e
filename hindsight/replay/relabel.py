"""Relabel strategies as pure, vectorised index functions (paper section 4.5).

Every function takes an explicit `np.random.Generator` and returns indices; none touches
storage. For the transition (episode e, step t) of an episode with `length` real steps, the
achieved goals of its states are rows 0..length of `achieved_goal[e]`.
"""

from __future__ import annotations

import numpy as np


def sample_steps(
    lengths: np.ndarray, batch_size: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Transitions uniform over all stored transitions (the paper's buffer R): (episode rows,
    steps t in [0, length)). Drawing an episode first would give a step of a short episode
    more weight than a step of a long one."""
    return _uniform_over(lengths, batch_size, rng)


def _uniform_over(
    counts: np.ndarray, batch_size: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """(row, index < counts[row]) uniform over the sum(counts) items, by one draw of flat
    item numbers mapped to rows through the cumulative counts."""
    ends = np.cumsum(counts)
    flat = (rng.random(batch_size) * ends[-1]).astype(np.int64)
    rows = np.searchsorted(ends, flat, side="right")
    return rows, flat - (ends[rows] - counts[rows])


def future_steps(steps: np.ndarray, ep_lengths: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """State index t' uniform in t+1..length: a state reached after the action at t."""
    span = ep_lengths - steps  # number of candidates t+1..length, >= 1
    return steps + 1 + (rng.random(steps.shape[0]) * span).astype(np.int64)


def final_steps(ep_lengths: np.ndarray) -> np.ndarray:
    """The state after the last action, s_length (not s_{length-1}: a known off-by-one)."""
    return ep_lengths.copy()


def episode_steps(ep_lengths: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Any state 0..length of the same episode."""
    return (rng.random(ep_lengths.shape[0]) * (ep_lengths + 1)).astype(np.int64)


def goal_indices(
    strategy: str,
    episodes: np.ndarray,
    steps: np.ndarray,
    lengths: np.ndarray,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """(episode rows, state indices) whose achieved goals become the new goals."""
    ep_lengths = lengths[episodes]
    if strategy == "future":
        return episodes, future_steps(steps, ep_lengths, rng)
    if strategy == "final":
        return episodes, final_steps(ep_lengths)
    if strategy == "episode":
        return episodes, episode_steps(ep_lengths, rng)
    if strategy == "random":
        # Uniform over all stored states, s_0..s_length of every episode (rows past an
        # episode's length don't exist).
        return _uniform_over(lengths + 1, episodes.shape[0], rng)
    raise ValueError(f"strategy {strategy!r} has no relabel goals")


def relabel_mask(batch_size: int, relabel_prob: float, rng: np.random.Generator) -> np.ndarray:
    """Which samples of a minibatch get a hindsight goal (each with `relabel_prob`)."""
    return rng.random(batch_size) < relabel_prob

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
    """Uniform transitions over stored episodes: (episode rows, steps t in [0, length))."""
    episodes = (rng.random(batch_size) * lengths.shape[0]).astype(np.int64)
    steps = (rng.random(batch_size) * lengths[episodes]).astype(np.int64)
    return episodes, steps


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
        # Any stored state of any stored episode (rows past an episode's length don't exist).
        other = (rng.random(episodes.shape[0]) * lengths.shape[0]).astype(np.int64)
        return other, episode_steps(lengths[other], rng)
    raise ValueError(f"strategy {strategy!r} has no relabel goals")


def relabel_mask(batch_size: int, relabel_prob: float, rng: np.random.Generator) -> np.ndarray:
    """Which samples of a minibatch get a hindsight goal (each with `relabel_prob`)."""
    return rng.random(batch_size) < relabel_prob

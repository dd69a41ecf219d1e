"""Relabel strategies as pure, vectorised index functions (paper section 4.5).

Every function takes an explicit `np.random.Generator` and returns indices; none touches
storage. For the transition (episode e, step t) of an episode with `length` real steps, the
achieved goals of its states are rows 0..length of `achieved_goal[e]`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Layout:
    """How a flat transition number (0 .. total-1, episode after episode) maps to (episode,
    step). `EpisodeStorage.layout()` caches it between adds, so a minibatch needs no pass
    over every stored episode."""

    ends: np.ndarray
    """Cumulative lengths [E]."""
    common: int
    """The length every episode has, or 0 when they differ."""
    rows: np.ndarray | None
    """Episode of each flat transition [total] when lengths differ (a lookup, cheaper per
    draw than a binary search); None when `common` makes it a division."""


def layout_of(lengths: np.ndarray, table: bool = True) -> Layout:
    common = int(lengths[0]) if lengths.size and (lengths == lengths[0]).all() else 0
    rows = None if common or not table else np.repeat(np.arange(lengths.shape[0]), lengths)
    return Layout(np.cumsum(lengths), common, rows)


def sample_steps(
    lengths: np.ndarray,
    batch_size: int,
    rng: np.random.Generator,
    layout: Layout | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Transitions uniform over all stored transitions (the paper's buffer R): (episode rows,
    steps t in [0, length)). Drawing an episode first would give a step of a short episode
    more weight than a step of a long one (5.8x for a length-1 episode among length-50 ones).
    `layout` is `layout_of(lengths)`, precomputed."""
    return _uniform_over(lengths, batch_size, rng, layout or layout_of(lengths, table=False))


def _uniform_over(
    counts: np.ndarray, batch_size: int, rng: np.random.Generator, layout: Layout
) -> tuple[np.ndarray, np.ndarray]:
    """(row, index < counts[row]) uniform over the sum(counts) items: one draw of flat item
    numbers, mapped to rows by division when all counts are equal, else by the layout's
    lookup table or a binary search in the cumulative counts."""
    ends = layout.ends
    flat = (rng.random(batch_size) * ends[-1]).astype(np.int64)
    if layout.common:
        rows = flat // layout.common
        return rows, flat - rows * layout.common
    if layout.rows is not None:
        rows = layout.rows[flat]
    else:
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
    layout: Layout | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(episode rows, state indices) whose achieved goals become the new goals. `layout` is
    that of `lengths` (used by `random`)."""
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
        base = layout or layout_of(lengths, table=False)
        common = base.common + 1 if base.common else 0
        states = Layout(base.ends + np.arange(1, lengths.shape[0] + 1), common, None)
        return _uniform_over(lengths + 1, episodes.shape[0], rng, states)
    raise ValueError(f"strategy {strategy!r} has no relabel goals")


def relabel_mask(batch_size: int, relabel_prob: float, rng: np.random.Generator) -> np.ndarray:
    """Which samples of a minibatch get a hindsight goal (each with `relabel_prob`)."""
    return rng.random(batch_size) < relabel_prob

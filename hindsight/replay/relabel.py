"""The paper's sample (section 4.5): which stored transitions, and which goal each carries.

The index functions here are pure and vectorised: each takes an explicit
`np.random.Generator` and returns indices, and none touches storage. For the transition
(episode e, step t) of an episode with `length` real steps, the achieved goals of its states
are rows 0..length of `achieved_goal[e]`.

Two parts of the sampler apply them. `UniformDraw` is the paper's draw, uniform over all
stored transitions (the draws of replay options, in `replay.draw`, build on it).
`HindsightGoals` is the goal part: relabeling happens at sample time (as in baselines and
SB3), so a fraction `relabel_prob` = k / (k + 1) of each minibatch swaps its goal for an
achieved goal chosen by the strategy. With `actual_share`, part of those take instead what
another stored episode was asked to reach (mrl's "futureactual").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from hindsight.config import HerConfig
from hindsight.replay.storage import EpisodeStorage, Layout, layout_of
from hindsight.types import SequenceWindow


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


# The draw part's contract, and the paper's draw.


@dataclass(frozen=True)
class Drawn:
    """The transitions of one minibatch, B of them."""

    episode: np.ndarray
    """[B] storage rows."""
    step: np.ndarray
    """[B] steps, each below its episode's length."""
    weight: np.ndarray | None = None
    """[B] float32 importance weights (prioritised draws); None: all ones."""
    transition: np.ndarray | None = None
    """[B] int64 leaf ids e * T + t whose priorities the TD errors update; None: no priorities."""
    sequence: SequenceWindow | None = None
    """The observation windows the rows come from (`SequenceDraw`); None: plain transitions."""


class Draw(Protocol):
    def __call__(
        self, storage: EpisodeStorage, batch_size: int, rng: np.random.Generator
    ) -> Drawn: ...


class UniformDraw:
    """Uniform over all stored transitions, the paper's buffer R (`sample_steps`)."""

    def __call__(self, storage: EpisodeStorage, batch_size: int, rng: np.random.Generator) -> Drawn:
        lengths = storage.length[: storage.size]
        episode, step = sample_steps(lengths, batch_size, rng, storage.layout)
        return Drawn(episode, step)


def draw_within(
    storage: EpisodeStorage, episodes: np.ndarray, batch_size: int, rng: np.random.Generator
) -> Drawn:
    """Uniform over the transitions of the rows `episodes` only, whatever the run's draw: the
    normaliser's sample of the episodes just stored."""
    local, step = sample_steps(storage.length[episodes], batch_size, rng)
    return Drawn(np.asarray(episodes)[local], step)


# The goal part.


class HindsightGoals:
    """The goal part of the sampler: (goals [B, goal_dim], relabeled [B]) for drawn samples."""

    def __init__(self, strategy: str, relabel_prob: float, actual_share: float = 0.0) -> None:
        """`strategy` none relabels nothing, whatever `relabel_prob`."""
        if not 0.0 <= relabel_prob <= 1.0:
            raise ValueError(f"relabel_prob must be in [0, 1], got {relabel_prob}")
        self.strategy = strategy
        self.relabel_prob = 0.0 if strategy == "none" else relabel_prob
        self.actual_share = actual_share
        """Share of relabeled goals drawn from stored desired goals (HerConfig.actual_share)."""

    @classmethod
    def from_config(cls, her: HerConfig) -> HindsightGoals:
        """HER's relabel probability, capped at her.max_ratio."""
        return cls(her.strategy, min(her.relabel_prob, her.max_ratio), her.actual_share)

    def __call__(
        self,
        storage: EpisodeStorage,
        episode: np.ndarray,
        step: np.ndarray,
        stored_goal: np.ndarray,
        rng: np.random.Generator,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The goals of samples (episode, step) [B] whose stored desired goals are
        `stored_goal` [B, goal_dim] (left unchanged), and which of them were relabeled."""
        goal = stored_goal.copy()
        relabeled = relabel_mask(episode.shape[0], self.relabel_prob, rng)
        if not relabeled.any():
            return goal, relabeled
        idx = np.flatnonzero(relabeled)
        lengths = storage.length[: storage.size]
        goal_ep, goal_step = goal_indices(
            self.strategy, episode[idx], step[idx], lengths, rng, storage.layout
        )
        goal[idx] = _state_column(storage, goal_ep, goal_step, "achieved_goal")
        if self.actual_share > 0.0:
            # mrl's "actual" goals: what other episodes were asked to reach.
            actual = idx[rng.random(idx.shape[0]) < self.actual_share]
            act_ep, act_step = sample_steps(lengths, actual.shape[0], rng)
            goal[actual] = _state_column(storage, act_ep, act_step, "desired_goal")
        return goal, relabeled


def _state_column(
    storage: EpisodeStorage, episode: np.ndarray, step: np.ndarray, column: str
) -> np.ndarray:
    """`column` of the stored states (episode, step): whole rows, then the column."""
    return storage.rows_at(episode, step)[:, storage.columns[column]]

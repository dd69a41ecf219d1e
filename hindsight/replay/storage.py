"""Preallocated, episode-major replay storage with FIFO overwrite.

Layout (E episodes, horizon T): states have T+1 rows because the state after the last action
belongs to the episode (its achieved goal is the `final` goal); per-step data has T rows.
Next observations are never stored twice: they are `observation[:, 1:]`. How the stored
transitions are numbered (`Layout`) is plain data beside the rows, kept current by every add.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from hindsight.types import EpisodeBatch


@dataclass(frozen=True)
class Layout:
    """How a flat transition number (0 .. total-1, episode after episode) maps to (episode,
    step). Storage recomputes it on each add, so a minibatch needs no pass over every
    stored episode."""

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


def storage_bytes(episodes: int, horizon: int, row: int) -> int:
    """Bytes of `episodes` stored episodes of horizon T whose packed rows hold `row` floats
    (observation, two goals, action): [T+1, row] float32 plus per-step success, terminated
    and reward, plus the length."""
    return episodes * ((horizon + 1) * row * 4 + horizon * 9 + 8)


class EpisodeStorage:
    """Ring buffer of whole episodes; the oldest episode is overwritten first."""

    def __init__(
        self, capacity: int, horizon: int, obs_dim: int, goal_dim: int, action_dim: int
    ) -> None:
        if capacity < 1:
            raise ValueError(f"storage capacity must be >= 1 episode, got {capacity}")
        self.capacity = capacity
        self.horizon = horizon
        T = horizon
        # One packed float32 row per state: [observation | achieved_goal | desired_goal | action].
        # A transition then reads two adjacent rows (t and t+1) instead of five scattered
        # arrays, which is what makes random minibatches cheap on a large buffer. The named
        # fields below are episode-major views into it ([C, T+1, dim] or [C, T, dim]).
        widths = {
            "observation": obs_dim,
            "achieved_goal": goal_dim,
            "desired_goal": goal_dim,
            "action": action_dim,
        }
        self.packed = np.zeros((capacity, T + 1, sum(widths.values())), np.float32)
        self.columns: dict[str, slice] = {}
        start = 0
        for name, width in widths.items():
            self.columns[name] = slice(start, start + width)
            start += width
        self.observation = self.packed[:, :, self.columns["observation"]]
        self.achieved_goal = self.packed[:, :, self.columns["achieved_goal"]]
        self.desired_goal = self.packed[:, :T, self.columns["desired_goal"]]
        self.action = self.packed[:, :T, self.columns["action"]]
        self.success = np.zeros((capacity, T), np.float32)
        self.terminated = np.zeros((capacity, T), np.bool_)
        self.reward = np.full((capacity, T), np.nan, np.float32)
        """The env's own step reward of each transition; NaN where it was not recorded (a
        batch without it, a checkpoint from before it was kept). Sampling reads it only when
        the run keeps what compute_reward leaves out (`replay.residual`)."""
        self.length = np.zeros(capacity, np.int64)
        self.size = 0
        """Episodes currently stored."""
        self.next_index = 0
        """Row the next episode is written to."""
        self.layout = layout_of(self.length[:0])
        """The `Layout` of the stored episodes' lengths; replaced whenever they change."""

    def add(self, batch: EpisodeBatch) -> np.ndarray:
        """Store `batch`, overwriting the oldest episodes; returns the rows written."""
        n = batch.length.shape[0]
        if n > self.capacity:
            raise ValueError(f"batch of {n} episodes exceeds storage capacity {self.capacity}")
        if batch.observation.shape[1] != self.horizon + 1:
            raise ValueError(
                f"episodes have {batch.observation.shape[1] - 1} steps, storage horizon is "
                f"{self.horizon}"
            )
        rows = (self.next_index + np.arange(n)) % self.capacity
        for f in fields(EpisodeBatch):
            value = getattr(batch, f.name)
            getattr(self, f.name)[rows] = np.nan if value is None else value
        self.next_index = int((self.next_index + n) % self.capacity)
        self.size = min(self.size + n, self.capacity)
        self.layout = layout_of(self.length[: self.size])
        return rows

    def rows_at(self, episode: np.ndarray, step: np.ndarray) -> np.ndarray:
        """The packed rows of the states (episode, step), index arrays broadcast together:
        [..., row width]. One `take` on flat row numbers: about twice as fast as tuple
        fancy indexing, and `take` on a strided view of a column would copy the buffer."""
        flat = self.packed.reshape(-1, self.packed.shape[-1])
        return flat.take(episode * (self.horizon + 1) + step, axis=0)

    @property
    def num_transitions(self) -> int:
        return int(self.length[: self.size].sum())

    def state_dict(self) -> dict[str, np.ndarray | int]:
        arrays = {f.name: getattr(self, f.name)[: self.size] for f in fields(EpisodeBatch)}
        return {**arrays, "size": self.size, "next_index": self.next_index}

    def load_state_dict(self, state: dict[str, np.ndarray | int]) -> None:
        size = int(state["size"])
        if size > self.capacity:
            raise ValueError(f"saved storage holds {size} episodes, capacity is {self.capacity}")
        for f in fields(EpisodeBatch):
            getattr(self, f.name)[:size] = state.get(f.name, np.nan)  # older files: no reward
        self.size = size
        self.next_index = int(state["next_index"])
        self.layout = layout_of(self.length[:size])

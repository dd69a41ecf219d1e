"""Preallocated, episode-major replay storage with FIFO overwrite.

Layout (E episodes, horizon T): states have T+1 rows because the state after the last action
belongs to the episode (its achieved goal is the `final` goal); per-step data has T rows.
Next observations are never stored twice: they are `observation[:, 1:]`.
"""

from __future__ import annotations

from dataclasses import fields

import numpy as np

from hindsight.replay.relabel import Layout, layout_of
from hindsight.types import EpisodeBatch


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
        self.length = np.zeros(capacity, np.int64)
        self.size = 0
        """Episodes currently stored."""
        self.next_index = 0
        self._layout: Layout | None = None
        """Cached `relabel.layout_of` the stored lengths; reset whenever they change."""
        """Row the next episode is written to."""

    def add(self, batch: EpisodeBatch) -> np.ndarray:
        """Store `batch`, overwriting the oldest episodes; returns the rows written."""
        n = batch.num_episodes
        if n > self.capacity:
            raise ValueError(f"batch of {n} episodes exceeds storage capacity {self.capacity}")
        if batch.observation.shape[1] != self.horizon + 1:
            raise ValueError(
                f"episodes have {batch.observation.shape[1] - 1} steps, storage horizon is "
                f"{self.horizon}"
            )
        rows = (self.next_index + np.arange(n)) % self.capacity
        for f in fields(EpisodeBatch):
            getattr(self, f.name)[rows] = getattr(batch, f.name)
        self.next_index = int((self.next_index + n) % self.capacity)
        self.size = min(self.size + n, self.capacity)
        self._layout = None
        return rows

    @property
    def num_transitions(self) -> int:
        return int(self.length[: self.size].sum())

    def layout(self) -> Layout:
        """Cumulative lengths of the stored episodes and their common length (see
        `relabel.Layout`), computed once per change of storage, not per minibatch."""
        if self._layout is None:
            self._layout = layout_of(self.length[: self.size])
        return self._layout

    def state_dict(self) -> dict[str, np.ndarray | int]:
        arrays = {f.name: getattr(self, f.name)[: self.size] for f in fields(EpisodeBatch)}
        return {**arrays, "size": self.size, "next_index": self.next_index}

    def load_state_dict(self, state: dict[str, np.ndarray | int]) -> None:
        size = int(state["size"])
        if size > self.capacity:
            raise ValueError(f"saved storage holds {size} episodes, capacity is {self.capacity}")
        for f in fields(EpisodeBatch):
            getattr(self, f.name)[:size] = state[f.name]
        self.size = size
        self._layout = None
        self.next_index = int(state["next_index"])

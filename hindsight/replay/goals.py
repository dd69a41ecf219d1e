"""Which goal a sample carries: its own, or a hindsight goal (paper section 4.5).

Relabeling happens at sample time (as in baselines and SB3): a fraction `relabel_prob` =
k / (k + 1) of each minibatch swaps its goal for an achieved goal chosen by the strategy
(`relabel.goal_indices`, pure index functions). With `actual_share`, part of those take
instead what another stored episode was asked to reach (mrl's "futureactual").
"""

from __future__ import annotations

import numpy as np

from hindsight.config import HerConfig, ReplayConfig
from hindsight.replay import relabel
from hindsight.replay.storage import EpisodeStorage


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
    def from_config(cls, her: HerConfig, replay: ReplayConfig) -> HindsightGoals:
        """HER's relabel probability, capped at replay.her_max_ratio."""
        return cls(her.strategy, min(her.relabel_prob, replay.her_max_ratio), her.actual_share)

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
        relabeled = relabel.relabel_mask(episode.shape[0], self.relabel_prob, rng)
        if not relabeled.any():
            return goal, relabeled
        idx = np.flatnonzero(relabeled)
        lengths = storage.length[: storage.size]
        goal_ep, goal_step = relabel.goal_indices(
            self.strategy, episode[idx], step[idx], lengths, rng, storage.layout()
        )
        goal[idx] = _state_column(storage, goal_ep, goal_step, "achieved_goal")
        if self.actual_share > 0.0:
            # mrl's "actual" goals: what other episodes were asked to reach.
            actual = idx[rng.random(idx.shape[0]) < self.actual_share]
            act_ep, act_step = relabel.sample_steps(lengths, actual.shape[0], rng)
            goal[actual] = _state_column(storage, act_ep, act_step, "desired_goal")
        return goal, relabeled


def _state_column(
    storage: EpisodeStorage, episode: np.ndarray, step: np.ndarray, column: str
) -> np.ndarray:
    """`column` of the stored states (episode, step): whole rows, then the column, because
    `take` on a strided view would copy the buffer."""
    flat_rows = storage.packed.reshape(-1, storage.packed.shape[-1])
    rows = flat_rows.take(episode * (storage.horizon + 1) + step, axis=0)
    return rows[:, storage.columns[column]]

"""Stacked observations rebuilt from storage indices at sampling time (encoder.stack = N).

Storage keeps each observation once; a sample at (episode e, step t) reads the observations
of steps t-N+1 .. t-1 of the same episode, clamped at 0, so an episode's first steps repeat
its first observation (the padding) and no stack ever reaches into another episode. The
history depends on (e, t) only, never on the goal, so relabeling leaves it valid. The next
stack is that of the state the target bootstraps from: s_t+1, or s_t+k at the end of an
n-step window of k steps (k cut at termination and at the episode's end).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hindsight.replay.storage import EpisodeStorage


def history_steps(steps: np.ndarray, n: int) -> np.ndarray:
    """[..., n-1] the steps of the n-1 observations before each of `steps` [...], oldest
    first, clamped to the episode start."""
    return np.maximum(steps[..., None] + np.arange(1 - n, 0), 0)


def gather_history(
    storage: EpisodeStorage, episodes: np.ndarray, steps: np.ndarray, n: int
) -> np.ndarray:
    """[B, ..., n-1, obs_dim] the observations before (episodes[i], steps[i, ...]): `steps`
    is [B] or [B, K] (K bootstrap points of one sample, all in episode episodes[i])."""
    episode = episodes.reshape(episodes.shape + (1,) * steps.ndim)  # [B, 1, ...]
    picked = storage.rows_at(episode, history_steps(steps, n))[..., storage.columns["observation"]]
    return picked.reshape(*steps.shape, n - 1, -1)


@dataclass(frozen=True)
class ObservationStack:
    """The N-1 observations before s_t and before each state the target bootstraps from
    (`next_steps`: t+1 for one-step samples, t+k for an n-step window of k steps, [B, K]
    steps for lambda-returns' K bootstrap points); part of what the sampler draws."""

    n: int

    def __call__(
        self,
        storage: EpisodeStorage,
        episode: np.ndarray,
        step: np.ndarray,
        next_steps: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """(history [B, N-1, obs_dim], next history [B, (K,) N-1, obs_dim])."""
        return (
            gather_history(storage, episode, step, self.n),
            gather_history(storage, episode, next_steps, self.n),
        )

    @classmethod
    def of(cls, n: int) -> ObservationStack | None:
        """The stack of encoder.stack = n; None for n = 1 (no stack)."""
        return cls(n) if n > 1 else None

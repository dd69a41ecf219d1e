"""The HER sampler: uniform transitions, hindsight goals, rewards recomputed in batch.

Relabeling happens at sample time (as in baselines and SB3): a fraction `relabel_prob` =
k / (k + 1) of each minibatch swaps its goal for an achieved goal chosen by the strategy
(see `HerConfig.relabel_prob`). Sampling has no side effects on storage.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from hindsight.replay import relabel
from hindsight.replay.storage import EpisodeStorage

RewardFn = Callable[[np.ndarray, np.ndarray, Any], Any]


@dataclass
class TransitionBatch:
    """A minibatch for a learner. B rows; `goal` is the (maybe relabeled) desired goal."""

    observation: np.ndarray  # [B, obs_dim]
    goal: np.ndarray  # [B, goal_dim]
    action: np.ndarray  # [B, action_dim]
    reward: np.ndarray  # [B]
    next_observation: np.ndarray  # [B, obs_dim]
    terminated: np.ndarray  # [B] bool: a true terminal for `goal` (never a time limit)
    relabeled: np.ndarray  # [B] bool

    def __len__(self) -> int:
        return int(self.reward.shape[0])


class HerSampler:
    """Draws relabeled minibatches from an `EpisodeStorage`.

    `compute_reward` is the unwrapped env's own, called once per minibatch in this process.
    `compute_terminated`, when the env has one, decides termination for the chosen goal, so a
    relabeled transition never inherits a terminal flag that belonged to the original goal.
    """

    def __init__(
        self,
        compute_reward: RewardFn,
        strategy: str,
        relabel_prob: float,
        compute_terminated: RewardFn | None = None,
    ) -> None:
        if not 0.0 <= relabel_prob <= 1.0:
            raise ValueError(f"relabel_prob must be in [0, 1], got {relabel_prob}")
        self.compute_reward = compute_reward
        self.compute_terminated = compute_terminated
        self.strategy = strategy
        self.relabel_prob = 0.0 if strategy == "none" else relabel_prob

    def sample(
        self,
        storage: EpisodeStorage,
        batch_size: int,
        rng: np.random.Generator,
        episodes: np.ndarray | None = None,
    ) -> TransitionBatch:
        """A minibatch from all stored episodes, or only from the rows `episodes` if given."""
        if storage.size == 0:
            raise ValueError("cannot sample from an empty storage")
        rows = np.arange(storage.size) if episodes is None else np.asarray(episodes)
        lengths = storage.length[rows]
        local_ep, steps = relabel.sample_steps(lengths, batch_size, rng)
        ep = rows[local_ep]
        goal = storage.desired_goal[ep, steps]
        relabeled = relabel.relabel_mask(batch_size, self.relabel_prob, rng)
        if relabeled.any():
            idx = np.flatnonzero(relabeled)
            goal_ep, goal_step = relabel.goal_indices(
                self.strategy, ep[idx], steps[idx], storage.length[: storage.size], rng
            )
            goal[idx] = storage.achieved_goal[goal_ep, goal_step]
        # The reward of (s_t, a_t, s_{t+1}) is earned on arrival: the achieved goal of s_{t+1}.
        next_achieved = storage.achieved_goal[ep, steps + 1]
        reward = np.asarray(self.compute_reward(next_achieved, goal, {}), dtype=np.float32)
        return TransitionBatch(
            observation=storage.observation[ep, steps],
            goal=goal,
            action=storage.action[ep, steps],
            reward=reward.reshape(batch_size),
            next_observation=storage.observation[ep, steps + 1],
            terminated=self._terminated(storage, ep, steps, next_achieved, goal, relabeled),
            relabeled=relabeled,
        )

    def _terminated(
        self,
        storage: EpisodeStorage,
        ep: np.ndarray,
        steps: np.ndarray,
        next_achieved: np.ndarray,
        goal: np.ndarray,
        relabeled: np.ndarray,
    ) -> np.ndarray:
        if self.compute_terminated is not None:
            done = np.asarray(self.compute_terminated(next_achieved, goal, {}), dtype=np.bool_)
            return np.broadcast_to(done, steps.shape).copy()
        # Without a termination rule we cannot know if a new goal ends the episode: treat a
        # relabeled transition as continuing rather than copy the original goal's flag.
        return storage.terminated[ep, steps] & ~relabeled

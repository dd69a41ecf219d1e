"""The HER sampler: uniform transitions, hindsight goals, rewards recomputed in batch.

Relabeling happens at sample time (as in baselines and SB3): a fraction `relabel_prob` =
k / (k + 1) of each minibatch swaps its goal for an achieved goal chosen by the strategy
(see `HerConfig.relabel_prob`). Sampling has no side effects on storage.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from hindsight.replay import relabel
from hindsight.replay.stack import add_history
from hindsight.replay.storage import EpisodeStorage
from hindsight.types import TransitionBatch

_PAIR = np.arange(2)
RewardFn = Callable[[np.ndarray, np.ndarray, Any], Any]
TransitionRewardFn = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
"""(achieved goal of s_t, achieved goal of s_t+1, goal), each [B, goal_dim] -> rewards [B]."""
TerminationFn = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray]
"""(next achieved goal, goal, stored flag, relabeled) -> terminated [B]; see
`hindsight.envs.termination.TerminationRule`."""


class HerSampler:
    """Draws relabeled minibatches from an `EpisodeStorage`.

    `compute_reward` is the unwrapped env's own, called once per minibatch in this process.
    `compute_terminated`, when the env has one, decides termination for the chosen goal, so a
    relabeled transition never inherits a terminal flag that belonged to the original goal.
    `transition_reward`, when given, replaces `compute_reward` for rewards that also need the
    achieved goal before the step (the paper's shaped rewards; see `replay.rewards`).
    Each sample's discount is `gamma`, or 0 where its goal is reached for good (terminated).
    """

    def __init__(
        self,
        compute_reward: RewardFn,
        strategy: str,
        relabel_prob: float,
        compute_terminated: RewardFn | None = None,
        transition_reward: TransitionRewardFn | None = None,
        *,
        gamma: float,
        termination: TerminationFn | None = None,
        actual_share: float = 0.0,
        stack: int = 1,
    ) -> None:
        """`stack` N > 1 adds each sample's N-1 previous observations (`replay.stack`)."""
        if not 0.0 <= relabel_prob <= 1.0:
            raise ValueError(f"relabel_prob must be in [0, 1], got {relabel_prob}")
        if not 0.0 < gamma <= 1.0:
            raise ValueError(f"gamma must be in (0, 1], got {gamma}")
        self.gamma = gamma
        self.stack = stack
        self.compute_reward = compute_reward
        self.compute_terminated = compute_terminated
        self.transition_reward = transition_reward
        self.termination = termination
        """Decides instead of `compute_terminated` when given (the env's TerminationRule)."""
        self.strategy = strategy
        self.relabel_prob = 0.0 if strategy == "none" else relabel_prob
        self.actual_share = actual_share
        """Share of relabeled goals drawn from stored desired goals (HerConfig.actual_share)."""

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
        lengths = storage.length[: storage.size] if episodes is None else storage.length[episodes]
        layout = storage.layout() if episodes is None else None
        local_ep, steps = relabel.sample_steps(lengths, batch_size, rng, layout)
        ep = local_ep if episodes is None else np.asarray(episodes)[local_ep]
        # Rows t and t+1 of each sampled transition in one gather: [B, 2, width]. `take` on
        # flat row numbers is about twice as fast as tuple fancy indexing here.
        flat_rows = storage.packed.reshape(-1, storage.packed.shape[-1])
        row = ep * (storage.horizon + 1) + steps
        pair = flat_rows.take(row[:, None] + _PAIR, axis=0)
        current, following = pair[:, 0], pair[:, 1]
        cols = storage.columns
        goal = current[:, cols["desired_goal"]]  # a copy: fancy indexing never aliases storage
        relabeled = relabel.relabel_mask(batch_size, self.relabel_prob, rng)
        if relabeled.any():
            idx = np.flatnonzero(relabeled)
            all_lengths = storage.length[: storage.size]
            goal_ep, goal_step = relabel.goal_indices(
                self.strategy,
                ep[idx],
                steps[idx],
                all_lengths,
                rng,
                storage.layout(),
            )
            # Whole rows, then the column: `take` on a strided view would copy the buffer.
            goal_rows = flat_rows.take(goal_ep * (storage.horizon + 1) + goal_step, axis=0)
            goal[idx] = goal_rows[:, cols["achieved_goal"]]
            if self.actual_share > 0.0:
                # mrl's "actual" goals: what other episodes were asked to reach.
                act = idx[rng.random(idx.shape[0]) < self.actual_share]
                act_ep, act_step = relabel.sample_steps(all_lengths, act.shape[0], rng)
                act_rows = flat_rows.take(act_ep * (storage.horizon + 1) + act_step, axis=0)
                goal[act] = act_rows[:, cols["desired_goal"]]
        # The reward of (s_t, a_t, s_{t+1}) is earned on arrival: the achieved goal of s_{t+1}.
        next_achieved = following[:, cols["achieved_goal"]]
        if self.transition_reward is not None:
            achieved = current[:, cols["achieved_goal"]]
            reward = np.asarray(self.transition_reward(achieved, next_achieved, goal), np.float32)
        else:
            reward = np.asarray(self.compute_reward(next_achieved, goal, {}), dtype=np.float32)
        terminated = self._terminated(storage, ep, steps, next_achieved, goal, relabeled)
        batch = TransitionBatch(
            observation=current[:, cols["observation"]],
            goal=goal,
            action=current[:, cols["action"]],
            reward=reward.reshape(batch_size),
            next_observation=following[:, cols["observation"]],
            discount=np.where(terminated, 0.0, self.gamma).astype(np.float32),
            terminated=terminated,
            relabeled=relabeled,
        )
        if self.stack > 1:
            add_history(batch, storage, ep, steps, self.stack)
        return batch

    def _terminated(
        self,
        storage: EpisodeStorage,
        ep: np.ndarray,
        steps: np.ndarray,
        next_achieved: np.ndarray,
        goal: np.ndarray,
        relabeled: np.ndarray,
    ) -> np.ndarray:
        if self.termination is not None:
            stored = storage.terminated[ep, steps]
            return self.termination(next_achieved, goal, stored, relabeled)
        if self.compute_terminated is not None:
            done = np.asarray(self.compute_terminated(next_achieved, goal, {}), dtype=np.bool_)
            if done.ndim == 0:  # a continuing task's constant answer (Fetch returns False)
                return np.full(steps.shape, bool(done))
            return done.reshape(steps.shape)
        # Without a termination rule we cannot know if a new goal ends the episode: treat a
        # relabeled transition as continuing rather than copy the original goal's flag.
        return storage.terminated[ep, steps] & ~relabeled

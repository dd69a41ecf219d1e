"""What each sample's TD target is made of: reward, discount and the state it bootstraps from.

The learner's target is `reward + discount * V(next_observation, goal)`; this part decides
the three for the goal each sample carries. The discount is gamma^k for a bootstrap k steps
ahead, or 0 where the goal's episode ended (`termination`), so the learner never needs to
know why. `OneStepTarget` is plain HER; issue 13's windows (`replay.window`) sum k rewards
first (`NStepTarget`, fixed or floating k) or average the k-step targets (`LambdaTarget`).
Every reward is recomputed for the sample's goal (`rewards.StepReward`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from hindsight.config import ReplayConfig
from hindsight.replay import window
from hindsight.replay.rewards import StepReward
from hindsight.replay.storage import EpisodeStorage
from hindsight.replay.termination import Termination, TerminationRule


@dataclass(frozen=True)
class Target:
    """The target fields of a `TransitionBatch` for B samples (K bootstrap points: lambda)."""

    reward: np.ndarray
    """[B] float32, or [B, D] per reward dimension."""
    next_observation: np.ndarray
    """[B, obs_dim], or [B, K, obs_dim]."""
    discount: np.ndarray
    """[B] float32, or [B, K]."""
    terminated: np.ndarray
    """[B] bool: the window ended for the sample's goal."""
    next_steps: np.ndarray
    """[B] or [B, K]: the steps of the states it bootstraps from (their stacks are read)."""


class TargetPart(Protocol):
    def __call__(
        self,
        storage: EpisodeStorage,
        episode: np.ndarray,
        step: np.ndarray,
        rows: np.ndarray,
        goal: np.ndarray,
        relabeled: np.ndarray,
        rng: np.random.Generator,
    ) -> Target:
        """The target of samples (episode, step) [B] under `goal` [B, goal_dim]; `rows`
        [B, 2, width] are their packed states s_t and s_t+1, gathered by the sampler."""
        ...


def _check_gamma(gamma: float) -> None:
    if not 0.0 < gamma <= 1.0:
        raise ValueError(f"gamma must be in (0, 1], got {gamma}")


def terminated_at(
    termination: Termination,
    storage: EpisodeStorage,
    episode: np.ndarray,
    step: np.ndarray,
    next_achieved: np.ndarray,
    goal: np.ndarray,
    relabeled: np.ndarray,
) -> np.ndarray:
    """[N] whether reaching `next_achieved` after (episode, step) [N] ends it for `goal`,
    from the step's stored flag and success under the real goal."""
    stored = storage.terminated[episode, step]
    success = storage.success[episode, step] > 0.5
    done = termination(next_achieved, goal, stored, relabeled, success)
    return np.asarray(done, np.bool_).reshape(stored.shape)


@dataclass(frozen=True)
class OneStepTarget:
    """r(ag_t+1, goal) + gamma V(s_t+1), the discount 0 where the goal's episode ended."""

    reward: StepReward
    gamma: float
    termination: Termination = field(default_factory=TerminationRule)

    def __post_init__(self) -> None:
        _check_gamma(self.gamma)

    def __call__(
        self,
        storage: EpisodeStorage,
        episode: np.ndarray,
        step: np.ndarray,
        rows: np.ndarray,
        goal: np.ndarray,
        relabeled: np.ndarray,
        rng: np.random.Generator,
    ) -> Target:
        cols, B = storage.columns, episode.shape[0]
        # The reward of (s_t, a_t, s_{t+1}) is earned on arrival: the achieved goal of s_{t+1}.
        achieved = rows[:, 0, cols["achieved_goal"]]
        next_achieved = rows[:, 1, cols["achieved_goal"]]
        reward = self.reward(achieved, next_achieved, goal).reshape(B, -1)
        terminated = terminated_at(
            self.termination, storage, episode, step, next_achieved, goal, relabeled
        )
        return Target(
            reward=reward if self.reward.per_dimension else reward.reshape(B),
            next_observation=rows[:, 1, cols["observation"]],
            discount=np.where(terminated, 0.0, self.gamma).astype(np.float32),
            terminated=terminated,
            next_steps=step + 1,
        )


@dataclass(frozen=True)
class Window:
    """The n-step window after each of B samples, for its goal (see `replay.window`)."""

    states: np.ndarray
    """[B, n+1] state indices t..t+n, clamped to the episode's last state."""
    observation: np.ndarray
    """[B, n+1, obs_dim] their observations."""
    returns: np.ndarray
    """[B, n(, D)] k-step returns R_k, k = 1..n."""
    valid: np.ndarray
    """[B, n] window steps inside the episode and before any termination."""
    done: np.ndarray
    """[B, n] the (valid) window step ends the episode for the goal."""
    powers: np.ndarray
    """[n] float32 gamma^k, k = 1..n."""


@dataclass(frozen=True)
class ReturnWindow:
    """Rewards and terminations of the n steps after each sample, each in one batched call.
    `real_goals_only` cuts relabeled samples to one step (their window's actions were
    chosen for another goal: replay.n_step_goals = real)."""

    reward: StepReward
    gamma: float
    n: int
    termination: Termination = field(default_factory=TerminationRule)
    real_goals_only: bool = False

    def __post_init__(self) -> None:
        _check_gamma(self.gamma)

    def __call__(
        self,
        storage: EpisodeStorage,
        episode: np.ndarray,
        step: np.ndarray,
        goal: np.ndarray,
        relabeled: np.ndarray,
    ) -> Window:
        n, cols, B = self.n, storage.columns, episode.shape[0]
        lengths = storage.length[episode]
        states = window.state_indices(step, lengths, n)  # [B, n+1]
        flat_rows = storage.packed.reshape(-1, storage.packed.shape[-1])
        rows = flat_rows.take(episode[:, None] * (storage.horizon + 1) + states, axis=0)
        achieved = rows[:, :, cols["achieved_goal"]]
        goals = np.repeat(goal, n, axis=0)  # [B*n, G], row b*n + j
        before = achieved[:, :-1].reshape(B * n, -1)
        after = achieved[:, 1:].reshape(B * n, -1)
        reward = self.reward(before, after, goals).reshape(B, n, -1)
        if not self.reward.per_dimension:
            reward = reward[:, :, 0]
        at = np.minimum(states[:, :-1], storage.horizon - 1).reshape(-1)
        episodes, relabeled_n = np.repeat(episode, n), np.repeat(relabeled, n)
        done = terminated_at(self.termination, storage, episodes, at, after, goals, relabeled_n)
        done = done.reshape(B, n)
        valid = window.valid_steps(step, lengths, done)
        if self.real_goals_only:
            valid[relabeled, 1:] = False  # one-step targets for relabeled goals
        returns = window.k_step_returns(reward, valid, self.gamma)  # [B, n(, D)]
        powers = (self.gamma ** np.arange(1, n + 1)).astype(np.float32)
        observation = rows[:, :, cols["observation"]]
        return Window(states, observation, returns, valid, done & valid, powers)


@dataclass(frozen=True)
class NStepTarget:
    """R_k + gamma^k V(s_t+k): k = n cut to the window (fixed), or drawn uniformly in
    [1, n] per sample at every sampling, then cut (floating)."""

    window: ReturnWindow
    floating: bool = False

    def __call__(
        self,
        storage: EpisodeStorage,
        episode: np.ndarray,
        step: np.ndarray,
        rows: np.ndarray,
        goal: np.ndarray,
        relabeled: np.ndarray,
        rng: np.random.Generator,
    ) -> Target:
        w = self.window(storage, episode, step, goal, relabeled)
        k = window.draw_k(w.valid, self.window.n, self.floating, rng)
        b = np.arange(episode.shape[0])
        terminated = w.done[b, k - 1]
        return Target(
            reward=w.returns[b, k - 1],
            next_observation=w.observation[b, k],
            discount=np.where(terminated, 0.0, w.powers[k - 1]).astype(np.float32),
            terminated=terminated,
            next_steps=w.states[b, k],
        )


@dataclass(frozen=True)
class LambdaTarget:
    """MHER(lambda): the lambda^(k-1)-weighted mean of the k-step targets k = 1..n, so the
    learner bootstraps at every k of the window (discount [B, n])."""

    window: ReturnWindow
    td_lambda: float

    def __call__(
        self,
        storage: EpisodeStorage,
        episode: np.ndarray,
        step: np.ndarray,
        rows: np.ndarray,
        goal: np.ndarray,
        relabeled: np.ndarray,
        rng: np.random.Generator,
    ) -> Target:
        w = self.window(storage, episode, step, goal, relabeled)
        weight = window.lambda_weights(w.valid, self.td_lambda)  # [B, n]
        per_k = weight[..., None] if w.returns.ndim == 3 else weight
        return Target(
            reward=(w.returns * per_k).sum(axis=1).astype(np.float32),
            next_observation=w.observation[:, 1:],
            discount=(weight * w.powers * ~w.done).astype(np.float32),
            terminated=np.asarray(w.done.any(axis=1)),
            next_steps=w.states[:, 1:],
        )


def target_for(
    replay: ReplayConfig,
    reward: StepReward,
    gamma: float,
    termination: Termination | None = None,
) -> TargetPart:
    """The run's target: one-step, or the window of replay.n_step > 1 in its mode.
    `termination` defaults to the stored flags (`TerminationRule()`)."""
    termination = termination or TerminationRule()
    if not replay.windowed:
        return OneStepTarget(reward, gamma, termination)
    real_only = replay.n_step_goals == "real"
    returns = ReturnWindow(reward, gamma, replay.n_step, termination, real_only)
    if replay.n_step_mode == "lambda":
        return LambdaTarget(returns, replay.td_lambda)
    return NStepTarget(returns, floating=replay.n_step_mode == "floating")

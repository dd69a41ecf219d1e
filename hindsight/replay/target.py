"""What each sample's TD target is made of: reward, termination and discount; the targets.

The learner's target is `reward + discount * V(next_observation, goal)`; a target part
decides the three for the goal each sample carries. The reward is recomputed for that goal
(`replay.rewards`: the env's own, `GoalReward`, or one that replaces or adds to it), and the
discount is gamma^k for a bootstrap k steps ahead, or 0 where the goal's episode ended
(`replay.termination`), so the learner never needs to know why. `OneStepTarget` is plain
HER; `NStepTarget` and `LambdaTarget` sum k rewards first or average the k-step targets,
over the windows of `replay.window`. `target_for` picks the run's target from its config.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from hindsight.config import ReplayConfig
from hindsight.replay.rewards import Residual, StepReward, StepRewards
from hindsight.replay.storage import EpisodeStorage
from hindsight.replay.termination import Termination, TerminationRule, terminated_at
from hindsight.replay.window import ReturnWindow, check_gamma, draw_k, lambda_weights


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


@dataclass(frozen=True)
class OneStepTarget:
    """r(ag_t+1, goal) + gamma V(s_t+1), the discount 0 where the goal's episode ended."""

    reward: StepReward
    gamma: float
    termination: Termination = field(default_factory=TerminationRule)
    residual: Residual | None = None
    """What compute_reward leaves out of the env's reward, put back (scalar rewards only)."""

    def __post_init__(self) -> None:
        check_gamma(self.gamma)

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
        if self.residual is not None and self.residual.in_force:
            stored_goal = rows[:, 0, cols["desired_goal"]]
            at = StepRewards(episode, step, next_achieved, stored_goal, relabeled)
            reward = self.residual.apply(reward.reshape(B), storage, at).reshape(B, 1)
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
        k = draw_k(w.valid, self.window.n, self.floating, rng)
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
        weight = lambda_weights(w.valid, self.td_lambda)  # [B, n]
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
    residual: Residual | None = None,
) -> TargetPart:
    """The run's target: one-step, or the window of replay.n_step > 1 in its mode.
    `termination` defaults to the stored flags (`TerminationRule()`); `residual` (None: none)
    puts back what compute_reward leaves out of the env's reward."""
    termination = termination or TerminationRule()
    if not replay.windowed:
        return OneStepTarget(reward, gamma, termination, residual)
    real_only = replay.n_step_goals == "real"
    returns = ReturnWindow(reward, gamma, replay.n_step, termination, real_only, residual)
    if replay.n_step_mode == "lambda":
        return LambdaTarget(returns, replay.td_lambda)
    return NStepTarget(returns, floating=replay.n_step_mode == "floating")

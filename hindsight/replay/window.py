"""Return windows: the n steps after each sample, their rewards, ends and k-step returns.

A sample (episode e, step t) of an episode with `length` real steps has the window steps
t, t+1, ..., t+n-1. Step j of the window earns reward r_j = reward(ag_{t+j+1}, goal) for the
sample's goal and ends the episode when `done_j` (termination for that goal). The window stops
at the first termination and at the episode's end: `valid[b, j]` says whether step j is in it.
The k-step return is R_k = sum_{j<k} gamma^j r_j, bootstrapped with gamma^k Q'(s_{t+k}) unless
the window terminated at step k-1.

The functions below are pure and vectorised; `ReturnWindow` computes a batch's windows in
one call, and the targets built on them (`target.NStepTarget`, `target.LambdaTarget`) sit
beside the one-step target.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hindsight.replay.rewards import Residual, StepReward, StepRewards
from hindsight.replay.storage import EpisodeStorage
from hindsight.replay.termination import Termination, TerminationRule, terminated_at


def check_gamma(gamma: float) -> None:
    if not 0.0 < gamma <= 1.0:
        raise ValueError(f"gamma must be in (0, 1], got {gamma}")


def state_indices(steps: np.ndarray, lengths: np.ndarray, n: int) -> np.ndarray:
    """[B, n+1] state indices t..t+n, clamped to the last state s_length (rows past the window
    are read but masked by `valid_steps`)."""
    return np.minimum(steps[:, None] + np.arange(n + 1), lengths[:, None])


def valid_steps(steps: np.ndarray, lengths: np.ndarray, done: np.ndarray) -> np.ndarray:
    """[B, n] bool: window step j lies inside the episode and no earlier step terminated."""
    n = done.shape[1]
    inside = steps[:, None] + np.arange(n) < lengths[:, None]
    done = done & inside
    ended_before = np.cumsum(done, axis=1) - done > 0
    return inside & ~ended_before


def k_step_returns(reward: np.ndarray, valid: np.ndarray, gamma: float) -> np.ndarray:
    """R[:, k-1] = sum_{j<k} gamma^j r_j over the valid steps, for k = 1..n. `reward` is
    [B, n] or [B, n, D] (one column per reward dimension); the result has its shape."""
    weight = (gamma ** np.arange(valid.shape[1]))[None, :] * valid
    if reward.ndim == 3:
        weight = weight[..., None]
    return np.cumsum(reward * weight, axis=1, dtype=np.float64).astype(np.float32)


def draw_k(valid: np.ndarray, n: int, floating: bool, rng: np.random.Generator) -> np.ndarray:
    """[B] window lengths k: n (fixed) or uniform in [1, n] drawn per sample (floating), then
    cut to the valid part of the window (>= 1: step t itself is always valid)."""
    available = valid.sum(axis=1)
    if not floating:
        return available
    k = rng.integers(1, n + 1, size=valid.shape[0])
    return np.minimum(k, available)


def lambda_weights(valid: np.ndarray, lam: float) -> np.ndarray:
    """[B, n] weights of the k-step targets k = 1..n in MHER(lambda): lambda^(k-1) over the
    available k, normalised to sum to 1 per sample (k past the window's end get 0)."""
    w = (lam ** np.arange(valid.shape[1]))[None, :] * valid
    return np.asarray(w / w.sum(axis=1, keepdims=True), np.float32)


@dataclass(frozen=True)
class Window:
    """The n-step window after each of B samples, for its goal (see the functions above)."""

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
    residual: Residual | None = None
    """What compute_reward leaves out of the env's reward, put back (scalar rewards only)."""

    def __post_init__(self) -> None:
        check_gamma(self.gamma)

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
        states = state_indices(step, lengths, n)  # [B, n+1]
        rows = storage.rows_at(episode[:, None], states)
        achieved = rows[:, :, cols["achieved_goal"]]
        goals = np.repeat(goal, n, axis=0)  # [B*n, G], row b*n + j
        before = achieved[:, :-1].reshape(B * n, -1)
        after = achieved[:, 1:].reshape(B * n, -1)
        reward: np.ndarray = self.reward(before, after, goals).reshape(B, n, -1)
        if not self.reward.per_dimension:
            reward = reward[:, :, 0]
        at = np.minimum(states[:, :-1], storage.horizon - 1).reshape(-1)
        episodes, relabeled_n = np.repeat(episode, n), np.repeat(relabeled, n)
        if self.residual is not None:
            stored_goals = rows[:, :-1, cols["desired_goal"]].reshape(B * n, -1)
            steps = StepRewards(episodes, at, after, stored_goals, relabeled_n)
            reward = self.residual.apply(reward.reshape(-1), storage, steps).reshape(B, n)
        done = terminated_at(self.termination, storage, episodes, at, after, goals, relabeled_n)
        done = done.reshape(B, n)
        valid = valid_steps(step, lengths, done)
        if self.real_goals_only:
            valid[relabeled, 1:] = False  # one-step targets for relabeled goals
        returns = k_step_returns(reward, valid, self.gamma)  # [B, n(, D)]
        powers = (self.gamma ** np.arange(1, n + 1)).astype(np.float32)
        observation = rows[:, :, cols["observation"]]
        return Window(states, observation, returns, valid, done & valid, powers)

"""n-step return windows as pure, vectorised array functions (issue 13).

A sample (episode e, step t) of an episode with `length` real steps has the window steps
t, t+1, ..., t+n-1. Step j of the window earns reward r_j = reward(ag_{t+j+1}, goal) for the
sample's goal and ends the episode when `done_j` (termination for that goal). The window stops
at the first termination and at the episode's end: `valid[b, j]` says whether step j is in it.
The k-step return is R_k = sum_{j<k} gamma^j r_j, bootstrapped with gamma^k Q'(s_{t+k}) unless
the window terminated at step k-1.
"""

from __future__ import annotations

import numpy as np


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

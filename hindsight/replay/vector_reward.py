"""Multi-reward critics (MROCS): a vector of D sparse rewards per transition.

The default rule gives one reward per goal dimension, 0 where |achieved_d - goal_d| is within
the tolerance and -1 elsewhere; a user function (`module:function`) can return any D columns,
e.g. the gripper and the object separately. The sampler recomputes the vector for the goal
each sample carries, so relabeled samples get their new goal's rewards. The env's own
`compute_reward` stays the success criterion of evaluation.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

import numpy as np

from hindsight.config import ReplayConfig
from hindsight.config.checks import ConfigError

VectorRewardFn = Callable[[np.ndarray, np.ndarray, Any], np.ndarray]
"""(achieved_goal [N, G], goal [N, G], info) -> rewards [N, D] float32."""


def per_dimension_reward(tolerance: float) -> VectorRewardFn:
    """-1 per goal dimension not yet within `tolerance` of the goal, 0 per reached one."""

    def reward(achieved_goal: np.ndarray, goal: np.ndarray, info: Any) -> np.ndarray:
        return -(np.abs(achieved_goal - goal) > tolerance).astype(np.float32)

    return reward


def load_vector_reward(spec: str) -> VectorRewardFn:
    """The function named by a `module:function` entry point."""
    module_name, _, attr = spec.partition(":")
    try:
        fn = getattr(importlib.import_module(module_name), attr)
    except (ImportError, AttributeError) as err:
        raise ConfigError(
            f"replay.vector_reward {spec!r} cannot be loaded ({err}): give an importable "
            "'module:function'"
        ) from err
    if not callable(fn):
        raise ConfigError(f"replay.vector_reward {spec!r} is not a function")
    return fn  # type: ignore[no-any-return]


def build_vector_reward(config: ReplayConfig, goal_dim: int) -> tuple[VectorRewardFn | None, int]:
    """(the vector reward, D) of a run; (None, 1) for scalar rewards. D is read by calling
    the function once on two zero goals, so a user function needs no extra declaration."""
    if config.reward_mode == "scalar":
        return None, 1
    if config.vector_reward is None:
        return per_dimension_reward(config.reward_tolerance), goal_dim
    fn = load_vector_reward(config.vector_reward)
    probe = np.zeros((2, goal_dim), np.float32)
    out = np.asarray(fn(probe, probe, {}))
    if out.ndim != 2 or out.shape[0] != 2:
        raise ConfigError(
            f"replay.vector_reward must return [N, D] rewards for N goals, got shape {out.shape}"
        )
    return fn, int(out.shape[1])

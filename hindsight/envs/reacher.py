"""Reacher as a goal env, built with `GoalAdapter`.

`ReacherGoal-v0`: gymnasium's `Reacher-v5` (a two-link arm in the plane, 2-D torque action,
T = 50) with the fingertip's (x, y) as the achieved goal and the target's (x, y) as the
desired goal; success within `tolerance` (0.02 by default) and the sparse -1/0 reward of
`compute_reward`. The target is Reacher's own, drawn by its reset (uniform in the disc of
radius 0.2), so the goal distribution and the rendering are the original task's.

Reacher-v5's observation holds the target and the fingertip-minus-target vector. Both are
the desired goal in disguise: kept in the observation, a relabeled goal would contradict
them (the state would say "target here" while the goal says "there"), and the policy could
read the target from the state instead of the goal. The adapter therefore replaces them by
the fingertip position, which is part of the state (the arm's own geometry):

    observation = [cos q1, cos q2, sin q1, sin q2, dq1, dq2, fingertip x, fingertip y]
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.mujoco.reacher_v5 import ReacherEnv

from hindsight.envs.goal_adapter import GoalAdapter, within_distance
from hindsight.envs.mountain_car import check_kwargs

REACH = 0.21
"""Link lengths 0.1 + 0.11: the fingertip never leaves the disc of this radius."""


class GoalFreeObservation(gym.ObservationWrapper[np.ndarray, np.ndarray, np.ndarray]):
    """Reacher-v5's 10 observation entries -> the 8 above, without the target."""

    def __init__(self, env: ReacherEnv) -> None:
        super().__init__(env)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (8,), np.float32)

    def observation(self, observation: np.ndarray) -> np.ndarray:
        fingertip = observation[8:10] + observation[4:6]  # (fingertip - target) + target
        return np.concatenate([observation[:4], observation[6:8], fingertip]).astype(np.float32)


def fingertip(observation: np.ndarray) -> np.ndarray:
    """The achieved goal m(s): the last two entries of the adapted observation."""
    return observation[..., 6:8]


def reacher_goal(tolerance: float = 0.02, **reacher_kwargs: Any) -> GoalAdapter:
    """The adapter around a raw Reacher-v5 (the registered id adds the 50-step time limit);
    `reacher_kwargs` go to `ReacherEnv` (e.g. frame_skip)."""
    check_kwargs("ReacherGoal", numbers={"tolerance": tolerance}, flags={})
    if tolerance <= 0:
        raise ValueError(f"tolerance must be > 0 (got {tolerance}); Reacher's default is 0.02")
    inner = ReacherEnv(**reacher_kwargs)

    def target(rng: np.random.Generator) -> np.ndarray:
        # Read after the inner reset, which drew the target from its own (seeded) generator.
        return np.asarray(inner.goal, np.float32)

    return GoalAdapter(
        GoalFreeObservation(inner),
        achieved_goal=fingertip,
        sample_goal=target,
        goal_space=gym.spaces.Box(-REACH, REACH, (2,), np.float32),
        success=within_distance(tolerance),
        terminate_on_success=False,  # Reacher goes on; the time limit ends an episode
        env_terminates=False,
    )

"""A goal env that needs memory once its velocities are hidden (for the frame-stack measurement).

`PointMass`: a 2-D point driven by a force: v <- 0.9 v + 0.2 a, x <- clip(x + 0.1 v, -1, 1),
observation (x, v), achieved goal x, a random goal in [-0.8, 0.8]^2, success within 0.1,
T = 50. Stopping on the goal needs v: from x alone a policy cannot tell arriving from
overshooting. `HideVelocity` drops v from the observation (a plain gymnasium wrapper, so it
works on any Box env), which makes the task partially observable; `encoder.stack` brings
velocity back as differences of stacked positions.

    hindsight train --env benchmarks.memory_envs:point_mass --env-kwargs '{"hide_velocity": true}'
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from hindsight.envs import GoalAdapter, within_distance


class PointMass(gym.Env):
    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(self) -> None:
        self.observation_space = gym.spaces.Box(-5.0, 5.0, (4,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.x = np.zeros(2)
        self.v = np.zeros(2)

    def _obs(self) -> np.ndarray:
        return np.concatenate([self.x, self.v]).astype(np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> Any:
        super().reset(seed=seed)
        self.x = self.np_random.uniform(-0.8, 0.8, 2)
        self.v = np.zeros(2)
        return self._obs(), {}

    def step(self, action: np.ndarray) -> Any:
        self.v = 0.9 * self.v + 0.2 * np.clip(np.asarray(action, np.float64), -1.0, 1.0)
        self.x = np.clip(self.x + 0.1 * self.v, -1.0, 1.0)
        return self._obs(), 0.0, False, False, {}


class HideVelocity(gym.ObservationWrapper):
    """Keep only the first `keep` entries of a flat Box observation."""

    def __init__(self, env: gym.Env, keep: int) -> None:
        super().__init__(env)
        space = env.observation_space
        assert isinstance(space, gym.spaces.Box)
        self.keep = keep
        self.observation_space = gym.spaces.Box(
            space.low[:keep], space.high[:keep], (keep,), space.dtype
        )

    def observation(self, observation: np.ndarray) -> np.ndarray:
        return observation[: self.keep]


def point_mass(hide_velocity: bool = False) -> GoalAdapter:
    inner: gym.Env = gym.wrappers.TimeLimit(PointMass(), 50)
    if hide_velocity:
        inner = HideVelocity(inner, keep=2)
    return GoalAdapter(
        inner,
        achieved_goal=lambda obs: obs[..., :2],
        sample_goal=lambda rng: rng.uniform(-0.8, 0.8, 2).astype(np.float32),
        goal_space=gym.spaces.Box(-1.0, 1.0, (2,), np.float32),
        success=within_distance(0.1),
        terminate_on_success=False,
    )


class FlippedLine(gym.Env):
    """A point on a line whose actions push it the wrong way in half the episodes: x <-
    clip(x + 0.25 d a, -1, 1) with d = +-1 drawn per episode. The observation (x, cue) shows
    d as the cue at the first step only (0 afterwards), so acting well after that needs
    memory of it. Goals in [-0.75, 0.75] take up to 3 steps; T = 6."""

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(self) -> None:
        self.observation_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.x = 0.0
        self.d = 1.0

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> Any:
        super().reset(seed=seed)
        self.x, self.d = 0.0, float(self.np_random.choice([-1.0, 1.0]))
        return np.array([self.x, self.d], np.float32), {}

    def step(self, action: np.ndarray) -> Any:
        push = float(np.clip(np.asarray(action, np.float64).reshape(-1)[0], -1.0, 1.0))
        self.x = float(np.clip(self.x + 0.25 * self.d * push, -1.0, 1.0))
        return np.array([self.x, 0.0], np.float32), 0.0, False, False, {}


def flipped_line() -> GoalAdapter:
    """FlippedLine as a goal env: achieved goal x, success within 0.1."""
    return GoalAdapter(
        gym.wrappers.TimeLimit(FlippedLine(), 6),
        achieved_goal=lambda obs: obs[..., :1],
        sample_goal=lambda rng: rng.uniform(-0.75, 0.75, 1).astype(np.float32),
        goal_space=gym.spaces.Box(-1.0, 1.0, (1,), np.float32),
        success=within_distance(0.1),
        terminate_on_success=False,
    )

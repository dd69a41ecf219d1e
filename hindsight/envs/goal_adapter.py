"""Turn any gymnasium env with a flat Box observation into a goal env.

The user supplies the paper's map m: S -> G (`achieved_goal`), a goal sampler and a success
predicate f_g(s) with a tolerance; the adapter adds the `observation` / `achieved_goal` /
`desired_goal` dict, the sparse reward r = -[f_g(s') = 0] as a vectorised `compute_reward`,
`info["is_success"]`, and a vectorised `compute_terminated` so that HER can decide, for a
relabeled goal, whether reaching it ends the episode.

    env = GoalAdapter(
        gym.make("Pendulum-v1"),
        achieved_goal=lambda obs: obs[..., :2],
        sample_goal=lambda rng: np.array([1.0, 0.0]),
        goal_space=gym.spaces.Box(-1.0, 1.0, (2,)),
        success=within_distance(0.05),
    )
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

SuccessFn = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""(achieved [..., goal_dim], desired [..., goal_dim]) -> bool [...]; vectorised."""
GoalMap = Callable[[np.ndarray], np.ndarray]
"""m: observation [..., obs_dim] -> achieved goal [..., goal_dim]."""
GoalSampler = Callable[[np.random.Generator], np.ndarray]
"""Draws one desired goal [goal_dim] from the episode's generator."""


def within_distance(tolerance: float) -> SuccessFn:
    """Success when the Euclidean distance to the goal is at most `tolerance` (Fetch's rule)."""

    def success(achieved: np.ndarray, desired: np.ndarray) -> np.ndarray:
        return np.linalg.norm(achieved - desired, axis=-1) <= tolerance

    return success


def at_least(tolerance: float = 0.0) -> SuccessFn:
    """Success when every goal coordinate is reached or passed: achieved >= desired - tol
    (MountainCar's rule: position >= goal position, velocity >= goal velocity)."""

    def success(achieved: np.ndarray, desired: np.ndarray) -> np.ndarray:
        return np.all(achieved >= desired - tolerance, axis=-1)

    return success


class GoalAdapter(gym.Env[dict[str, Any], Any]):
    """A goal env around `env`. It is a plain Env, not a Wrapper, so that `unwrapped` is the
    adapter itself: the trainer takes `compute_reward` from `env.unwrapped`.

    `env_terminates`: whether the inner env's own termination ends the episode. Replay
    recomputes termination from `compute_terminated` (success only), so an inner terminal
    that the goal does not explain is not seen as terminal by the learner; keep it False
    for envs that can simply go on (MountainCar) and let the goal decide.
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        env: gym.Env,
        achieved_goal: GoalMap,
        sample_goal: GoalSampler,
        goal_space: gym.spaces.Box,
        success: SuccessFn,
        terminate_on_success: bool = False,
        env_terminates: bool = True,
    ) -> None:
        space = env.observation_space
        if not isinstance(space, gym.spaces.Box) or len(space.shape) != 1:
            raise ValueError(
                f"GoalAdapter needs a flat Box observation space, got {space}; flatten it "
                "first (gymnasium.wrappers.FlattenObservation)"
            )
        self.env = env
        self.achieved_goal_fn = achieved_goal
        self.sample_goal_fn = sample_goal
        self.success_fn = success
        self.terminate_on_success = bool(terminate_on_success)
        self.env_terminates = bool(env_terminates)
        self.action_space = env.action_space
        obs_space = gym.spaces.Box(space.low, space.high, space.shape, np.float32)
        self.observation_space = gym.spaces.Dict(
            {"observation": obs_space, "achieved_goal": goal_space, "desired_goal": goal_space}
        )
        spec_steps = env.spec.max_episode_steps if env.spec is not None else None
        self.max_episode_steps = spec_steps
        """The inner env's time limit, if it has one: the horizon when this one has none."""
        self._goal = np.zeros(goal_space.shape, np.float32)
        self._check_goal_map(space)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        # One seed drives both streams; derive the inner env's so goal and start differ.
        inner_seed = None if seed is None else int(self.np_random.integers(2**31 - 1))
        obs, info = self.env.reset(seed=inner_seed, options=options)
        goal = np.asarray(self.sample_goal_fn(self.np_random), np.float32)
        self._goal = goal.reshape(self._goal.shape)
        out = self._obs(obs)
        return out, {**info, "is_success": float(self._success(out["achieved_goal"]))}

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        obs, _, env_terminated, truncated, info = self.env.step(action)
        out = self._obs(obs)
        success = self._success(out["achieved_goal"])
        reward = float(self.compute_reward(out["achieved_goal"], self._goal, info))
        terminated = (success and self.terminate_on_success) or (
            bool(env_terminated) and self.env_terminates
        )
        return out, reward, terminated, bool(truncated), {**info, "is_success": float(success)}

    def compute_reward(
        self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any
    ) -> np.ndarray:
        """0 on success, -1 otherwise (computed on the next state's achieved goal)."""
        return self.success_fn(achieved_goal, desired_goal).astype(np.float32) - 1.0

    def compute_terminated(
        self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any
    ) -> np.ndarray:
        """Success ends the episode only when `terminate_on_success`; vectorised."""
        success = np.asarray(self.success_fn(achieved_goal, desired_goal), np.bool_)
        return success & self.terminate_on_success

    def close(self) -> None:
        self.env.close()

    def _obs(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        obs = np.asarray(obs, np.float32)
        achieved = np.asarray(self.achieved_goal_fn(obs), np.float32)
        return {"observation": obs, "achieved_goal": achieved, "desired_goal": self._goal.copy()}

    def _success(self, achieved: np.ndarray) -> bool:
        return bool(self.success_fn(achieved, self._goal))

    def _check_goal_map(self, space: gym.spaces.Box) -> None:
        """Fail at construction, not mid-training, if m(s) or the predicate has the wrong shape."""
        obs = np.zeros((3, *space.shape), np.float32)
        goal_shape = self._goal.shape
        achieved = np.asarray(self.achieved_goal_fn(obs))
        if achieved.shape != (3, *goal_shape):
            raise ValueError(
                f"achieved_goal maps a batch of observations [3, {space.shape[0]}] to shape "
                f"{achieved.shape}; it must return [3, {goal_shape[0]}] (index with obs[..., i] "
                "so it works on any leading shape) and match goal_space"
            )
        verdict = np.asarray(self.success_fn(achieved, achieved))
        if verdict.shape != (3,):
            raise ValueError(
                f"success predicate returned shape {verdict.shape} for 3 goals; it must reduce "
                "the last axis and return one bool per row"
            )

"""The goal env as storage and learners see it: flat float32 entries and `info["is_success"]`.

`FlatGoalEnv` wraps any goal env that `inspect_goal_env` accepted. It encodes the three
observation entries with their `Codec`s before anything is stored, and writes
`info["is_success"]` from the success source found at start-up, so a missing key can never
read as failure. Its `compute_reward` / `reached` take flat goals (what replay holds) and
decode them before calling the env's own `compute_reward`, which therefore always sees the
env's own goal format; `on_flat_goals` does the same for any other goal function of the env
(its `compute_terminated`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from hindsight.envs.spaces import Codec, codec_for

GOAL_KEYS = ("observation", "achieved_goal", "desired_goal")
GoalFn = Callable[[np.ndarray, np.ndarray, Any], Any]
"""A goal function of the env: fn(achieved_goal, desired_goal, info), e.g. compute_terminated."""
SUCCESS_KEYS = ("is_success", "success")
"""Info keys read for success, in this order; without either, success is the reward."""


def goal_codecs(space: gym.spaces.Dict) -> dict[str, Codec]:
    return {key: codec_for(space[key], key) for key in GOAL_KEYS}


def success_source(info: dict[str, Any]) -> str:
    """`is_success`, then `success`, else "reward" (compute_reward returned its success value)."""
    return next((key for key in SUCCESS_KEYS if key in info), "reward")


class FlatGoalEnv(gym.Wrapper):
    """`env` with flat float32 observation entries and a guaranteed `info["is_success"]`.

    `source`: the success source decided at start-up (None: decided per step by
    `success_source`). `success_reward`: the reward value meaning success (sparse rewards).
    `goal_layout`: how goal batches reach the env's functions (`GoalEnvInfo.goal_layout`).
    """

    def __init__(
        self,
        env: gym.Env,
        source: str | None = None,
        success_reward: float | None = None,
        goal_layout: str = "rows",
    ) -> None:
        super().__init__(env)
        self.codecs = goal_codecs(env.observation_space)  # type: ignore[arg-type]
        self.observation_space = gym.spaces.Dict(
            {key: codec.flat_space() for key, codec in self.codecs.items()}
        )
        self.source = source
        self.success_reward = success_reward
        self.goal_layout = goal_layout
        self.env_reward: GoalFn = env.unwrapped.compute_reward  # type: ignore[attr-defined]
        """The env's own compute_reward, on goals in its own format."""

    def reset(self, **kwargs: Any) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        return self.encode(obs), self._with_success(obs, info, in_step=False)

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], Any, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        return self.encode(obs), reward, terminated, truncated, self._with_success(obs, info)

    def encode(self, obs: dict[str, Any]) -> dict[str, np.ndarray]:
        return {key: codec.encode(obs[key]) for key, codec in self.codecs.items()}

    def compute_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any) -> Any:
        """The env's reward for flat goals [B, goal_dim], decoded to the env's format first."""
        return self.env_reward(self.env_goals(achieved_goal), self.env_goals(desired_goal), info)

    def on_flat_goals(self, fn: GoalFn) -> GoalFn:
        """`fn` of the env called with flat goals [B, goal_dim], decoded to its format first."""

        def call(achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any) -> Any:
            return fn(self.env_goals(achieved_goal), self.env_goals(desired_goal), info)

        return call

    @property
    def goal_cast(self) -> np.dtype[Any] | None:
        """The env's goal dtype when a cast alone turns flat goal rows into its own format (a
        1-D float Box taken as rows: every Fetch task, float64); None when the codec's
        decoding is needed. Replay then calls the env's functions through
        `goal_functions.CastGoals`, with the values `env_goals` would give."""
        space = self.codecs["achieved_goal"].space
        flat_box = isinstance(space, gym.spaces.Box) and len(space.shape) == 1
        if flat_box and np.issubdtype(space.dtype, np.floating) and self.goal_layout == "rows":
            return np.dtype(space.dtype)
        return None

    def env_goals(self, flat: np.ndarray) -> np.ndarray:
        """Flat goals [B, goal_dim] -> the env's own format, in the layout its functions take."""
        codec = self.codecs["achieved_goal"]
        goals = flat if codec.identity else codec.decode(flat)
        return goals.reshape(goals.shape[0], 1) if self.goal_layout == "column" else goals

    def reached(self, achieved_goal: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        """Success for flat goals [B, goal_dim]: the reward equals its success value."""
        if self.success_reward is None:
            raise ValueError("reached() needs the success reward of a sparse compute_reward")
        reward = np.asarray(self.compute_reward(achieved_goal, desired_goal, {}), np.float64)
        return reward.reshape(achieved_goal.shape[0]) == self.success_reward

    def _with_success(
        self, obs: dict[str, Any], info: dict[str, Any], in_step: bool = True
    ) -> dict[str, Any]:
        source = self.source or success_source(info)
        if in_step and source != "reward" and source not in info:
            raise ValueError(
                f"{type(self.unwrapped).__name__}.step() no longer reports info[{source!r}], "
                "which start-up found there and reads success from: report it at every step "
                "(or leave it out at every step: success is then read from compute_reward)"
            )
        if source == "reward":
            ag = self.codecs["achieved_goal"].encode(obs["achieved_goal"])[None]
            dg = self.codecs["desired_goal"].encode(obs["desired_goal"])[None]
            target = self.success_reward
            if target is None:  # reward at the goal itself: the success value of a sparse reward
                target = float(np.asarray(self.compute_reward(dg, dg, {})).reshape(-1)[0])
            success = float(np.asarray(self.compute_reward(ag, dg, {})).reshape(-1)[0]) == target
        else:
            success = bool(np.asarray(info.get(source, 0.0)).reshape(-1)[0])
        return {**info, "is_success": float(success)}

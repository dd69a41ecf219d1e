"""The paper's single-goal setting (section 4.3, Figure 4): the same desired goal every episode.

The goal is the one the env itself draws on `reset(seed=0)`, so it is a valid goal of the task,
the same for every training seed, every env copy and evaluation. The wrapper writes it into
`env.unwrapped.goal`, where gymnasium-robotics envs keep the goal that their step, reward and
`is_success` use, so what the env reports stays consistent with the observation.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from hindsight.envs.checks import EnvSpecError

SINGLE_GOAL_SEED = 0
"""Seed of the reset whose goal becomes the single goal."""


class SingleGoal(gym.Wrapper):
    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        obs, _ = env.reset(seed=SINGLE_GOAL_SEED)
        current = getattr(env.unwrapped, "goal", None)
        desired = np.asarray(obs["desired_goal"])
        if not isinstance(current, np.ndarray) or current.shape != desired.shape:
            name = type(env.unwrapped).__name__
            raise EnvSpecError(
                f"single_goal needs an env that keeps its desired goal in `unwrapped.goal` "
                f"(gymnasium-robotics envs do); {name} does not. Fix the goal inside the env "
                "instead, or train without --single-goal"
            )
        self.fixed_goal = desired.copy()

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self.env.unwrapped.goal = self.fixed_goal.copy()  # type: ignore[attr-defined]
        obs = dict(obs)
        obs["desired_goal"] = self.fixed_goal.copy()
        return obs, info

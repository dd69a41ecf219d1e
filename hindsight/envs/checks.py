"""Start-up checks that a gymnasium env is a usable goal env, with errors that say the fix."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from hindsight.types import GoalEnvInfo

GOAL_KEYS = ("observation", "achieved_goal", "desired_goal")


class EnvSpecError(ValueError):
    """The environment cannot be trained with HER as it is; the message says why and how."""


def inspect_goal_env(env: gym.Env, horizon: int | None = None) -> GoalEnvInfo:
    """Validate `env` and return its dimensions. Runs `compute_reward` once on a batch."""
    space = env.observation_space
    if not isinstance(space, gym.spaces.Dict):
        raise EnvSpecError(
            f"{_name(env)} has observation space {type(space).__name__}; HER needs a Dict space "
            f"with keys {', '.join(GOAL_KEYS)}. Wrap a plain env with hindsight's goal adapter "
            "or return dict observations"
        )
    missing = [k for k in GOAL_KEYS if k not in space.spaces]
    if missing:
        raise EnvSpecError(
            f"{_name(env)} observations lack the key(s) {', '.join(missing)}; a goal env must "
            f"provide {', '.join(GOAL_KEYS)}"
        )
    shapes: dict[str, tuple[int, ...]] = {}
    for key in GOAL_KEYS:
        sub = space[key]
        if not isinstance(sub, gym.spaces.Box) or len(sub.shape) != 1:
            raise EnvSpecError(f"observation[{key!r}] must be a flat Box space, got {sub}")
        shapes[key] = sub.shape
    goal_shape = shapes["achieved_goal"]
    if shapes["desired_goal"] != goal_shape:
        raise EnvSpecError(
            f"achieved_goal {goal_shape} and desired_goal {shapes['desired_goal']} "
            "must have the same shape"
        )
    check_compute_reward(env.unwrapped, goal_shape[0])
    return GoalEnvInfo(
        obs_dim=shapes["observation"][0],
        goal_dim=goal_shape[0],
        **_action_fields(env),
        horizon=_horizon(env, horizon),
    )


def check_compute_reward(env: Any, goal_dim: int, batch: int = 7) -> None:
    """`compute_reward` must exist and map [B, goal_dim] goals to B rewards in one call."""
    fn = getattr(env, "compute_reward", None)
    if not callable(fn):
        raise EnvSpecError(
            f"{type(env).__name__} has no compute_reward(achieved_goal, desired_goal, info); "
            "HER recomputes rewards for new goals with it. Add a vectorised compute_reward"
        )
    goals = np.zeros((batch, goal_dim))
    try:
        reward = np.asarray(fn(goals, goals + 1.0, {}))
    except Exception as exc:
        raise EnvSpecError(
            f"{type(env).__name__}.compute_reward failed on a batch of {batch} goals "
            f"({type(exc).__name__}: {exc}); it must accept arrays [B, goal_dim] and return [B] "
            "rewards (vectorise it with numpy)"
        ) from exc
    if reward.shape != (batch,):
        raise EnvSpecError(
            f"{type(env).__name__}.compute_reward returned shape {reward.shape} for a batch of "
            f"{batch} goals; it must be vectorised and return one reward per row, shape ({batch},)"
        )


def _action_fields(env: gym.Env) -> dict[str, Any]:
    space = env.action_space
    if isinstance(space, gym.spaces.Box):
        return {
            "action_dim": space.shape[0],
            "action_low": np.asarray(space.low, dtype=np.float32),
            "action_high": np.asarray(space.high, dtype=np.float32),
            "discrete_actions": None,
        }
    if isinstance(space, gym.spaces.Discrete):
        return {
            "action_dim": 1,
            "action_low": np.zeros(1, np.float32),
            "action_high": np.full(1, space.n - 1, np.float32),
            "discrete_actions": int(space.n),
        }
    raise EnvSpecError(f"unsupported action space {space}; use Box or Discrete")


def _horizon(env: gym.Env, horizon: int | None) -> int:
    if horizon is not None:
        return int(horizon)
    spec_steps = env.spec.max_episode_steps if env.spec is not None else None
    steps = spec_steps or getattr(env.unwrapped, "max_episode_steps", None)
    if not steps:
        raise EnvSpecError(
            f"{_name(env)} has no time limit, so the episode horizon T is unknown; register it "
            "with max_episode_steps or pass --horizon T (config field horizon)"
        )
    return int(steps)


def _name(env: gym.Env) -> str:
    return env.spec.id if env.spec is not None else type(env.unwrapped).__name__

"""Start-up checks that a gymnasium env is a usable goal env, with errors that say the fix."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from hindsight.envs.goal_env import GOAL_KEYS, goal_codecs
from hindsight.envs.probes import (
    ProbeError,
    probe_goals,
    probe_reward,
    probe_step_rewards,
    probe_success_source,
    probe_terminated,
)
from hindsight.envs.spaces import SpaceError, space_spec
from hindsight.types import GoalEnvInfo


class EnvSpecError(ValueError):
    """The environment cannot be trained with HER as it is; the message says why and how."""


def inspect_goal_env(
    env: gym.Env,
    horizon: int | None = None,
    reward_range: tuple[float, ...] | None = None,
    terminate_on_success: bool | None = None,
) -> GoalEnvInfo:
    """Validate `env`, probe its functions on batches and return what was found.

    `reward_range` and `terminate_on_success` are the user's declarations (config fields of
    the same names); None means detect."""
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
    try:
        codecs = goal_codecs(space)
    except SpaceError as exc:
        raise EnvSpecError(f"{_name(env)}: {exc}") from exc
    if space["achieved_goal"] != space["desired_goal"]:
        raise EnvSpecError(
            f"achieved_goal {space['achieved_goal']} and desired_goal {space['desired_goal']} "
            "must have the same space"
        )
    unwrapped = env.unwrapped
    goal_space = space["achieved_goal"]
    layout = check_compute_reward(unwrapped, goal_space)
    goals = goal_batches(probe_goals(goal_space, codecs["achieved_goal"]), layout)
    rewards = _reward_fields(unwrapped, goals, reward_range)
    source = _success_source(env, rewards)
    time_limit, steps = _horizon(env, horizon)
    reward_check, differ = probe_step_rewards(env, layout)
    return GoalEnvInfo(
        obs_dim=codecs["observation"].dim,
        goal_dim=codecs["achieved_goal"].dim,
        **_action_fields(env),
        horizon=steps,
        **rewards,
        success_source=source,
        **_termination(unwrapped, goals, terminate_on_success, rewards["success_reward"]),
        time_limit=time_limit,
        observation_encoding=codecs["observation"].describe(),
        goal_encoding=codecs["achieved_goal"].describe(),
        goal_diameter=codecs["achieved_goal"].diameter(),
        entry_spaces={key: space_spec(space[key]) for key in GOAL_KEYS},
        goal_layout=layout,
        reward_check=reward_check,
        step_rewards_differ=differ,
    )


def describe_env(info: GoalEnvInfo) -> str:
    """The start-up line's account of the env: what start-up found or was told."""
    low_high = "unknown" if info.reward_range is None else "[{:g}, {:g}]".format(*info.reward_range)
    success = info.success_source
    success = (
        f"info[{success!r}]" if success != "reward" else (f"reward == {info.success_reward:g}")
    )
    limit = "none" if info.time_limit is None else str(info.time_limit)
    return (
        f"reward range {low_high} ({info.reward_note}); success from {success}; "
        f"termination: {info.termination} ({info.termination_note}); horizon {info.horizon}"
        f" (env time limit {limit}); observation {info.observation_encoding}; "
        f"goal {info.goal_encoding}"
        + (", passed as [B, 1]" if info.goal_layout == "column" else "")
        + (f"; reward check: {info.reward_check}" if info.reward_check else "")
    )


def check_compute_reward(env: Any, goal_space: gym.Space, batch: int = 7) -> str:
    """`compute_reward` must exist and map a batch of B goals to B rewards in one call.

    Returns the goal layout that does: "rows", goals [B, *shape] as gymnasium-robotics
    passes them, or, for goals of a single value (Discrete), "column", [B, 1] as SB3's
    HER buffer passes them. Both are probed; the first that works is used."""
    fn = getattr(env, "compute_reward", None)
    if not callable(fn):
        raise EnvSpecError(
            f"{type(env).__name__} has no compute_reward(achieved_goal, desired_goal, info); "
            "HER recomputes rewards for new goals with it. Add a vectorised compute_reward"
        )
    goal_space.seed(1)
    goals = np.stack([np.asarray(goal_space.sample()) for _ in range(batch)])
    layouts = {"rows": goals}
    if goals.ndim == 1:
        layouts["column"] = goals[:, None]
    failures = []
    for layout, probe in layouts.items():
        try:
            reward = np.asarray(fn(probe, np.roll(probe, 1, axis=0), {}))
        except Exception as exc:
            failures.append(
                f"{type(env).__name__}.compute_reward failed on a batch of {batch} goals "
                f"({type(exc).__name__}: {exc}); it must accept arrays [B, goal_dim] and return "
                "[B] rewards (vectorise it with numpy)"
            )
            continue
        if reward.shape == (batch,):
            return layout
        failures.append(
            f"{type(env).__name__}.compute_reward returned shape {reward.shape} for a batch of "
            f"{batch} goals; it must be vectorised and return one reward per row, shape ({batch},)"
        )
    tried = "" if len(layouts) == 1 else f" (goals tried as [{batch}] and [{batch}, 1])"
    raise EnvSpecError(failures[0] + tried)


def goal_batches(goals: tuple[np.ndarray, ...], layout: str) -> tuple[np.ndarray, ...]:
    """Probe goals in the layout the env's functions take (`check_compute_reward`)."""
    return goals if layout == "rows" else tuple(g.reshape(g.shape[0], 1) for g in goals)


def _reward_fields(
    env: Any, goals: tuple[np.ndarray, ...], declared: tuple[float, ...] | None
) -> dict[str, Any]:
    probed, success, values = probe_reward(env.compute_reward, goals)
    env_declared = getattr(env, "reward_range", None)
    if declared is None and _finite_pair(env_declared):
        declared, who = tuple(env_declared), "declared by the env"  # type: ignore[arg-type]
    else:
        who = "declared: reward_range"
    if declared is not None:
        low, high = float(declared[0]), float(declared[1])
        return {"reward_range": (low, high), "reward_note": who, "success_reward": success}
    if success is not None:
        note = f"probed: sparse, {probed[0]:g} or {probed[1]:g} on success"
        return {"reward_range": probed, "reward_note": note, "success_reward": success}
    note = (
        f"compute_reward took {values} values on probe goals (not sparse), so its range is "
        "unknown and TD targets are not clipped; declare reward_range [low, high] to clip"
    )
    return {"reward_range": None, "reward_note": note, "success_reward": None}


def _success_source(env: gym.Env, rewards: dict[str, Any]) -> str:
    source = probe_success_source(env)
    if source == "reward" and rewards["success_reward"] is None:
        raise EnvSpecError(
            f"{_name(env)} reports neither info['is_success'] nor info['success'], and its "
            "compute_reward is not sparse, so success cannot be told from the reward; return "
            "info['is_success'] from step()"
        )
    return source


def _termination(
    env: Any,
    goals: tuple[np.ndarray, ...],
    declared: bool | None,
    success_reward: float | None,
) -> dict[str, Any]:
    fn = getattr(env, "compute_terminated", None)
    if declared and success_reward is None:
        raise EnvSpecError(
            "terminate_on_success needs to know when a relabeled goal is reached, and "
            f"{type(env).__name__}.compute_reward is not sparse; add a vectorised "
            "compute_terminated(achieved_goal, desired_goal, info) to the env instead"
        )
    if declared is not None:
        mode = "success" if declared else "stored"
        note = f"declared terminate_on_success={str(declared).lower()}"
        return {"termination": mode, "termination_note": note}
    if callable(fn):
        try:
            mode, warning = probe_terminated(fn, goals)
        except ProbeError as exc:
            raise EnvSpecError(f"{type(env).__name__}.{exc}") from exc
        note = warning or "compute_terminated, vectorised"
        return {"termination": mode, "termination_note": note}
    if success_reward is not None:
        note = (
            "no compute_terminated: detected from rollouts; relabeled transitions terminate on "
            "reaching their goal once episodes are seen to end whenever they succeed"
        )
        return {"termination": "detect", "termination_note": note}
    # Only a fix the tool accepts: terminate_on_success is refused for a shaped reward.
    note = (
        "no compute_terminated and a shaped reward: reaching a relabeled goal never ends its "
        "transition (ends for other reasons keep their flag); if success ends episodes, add a "
        "vectorised compute_terminated(achieved_goal, desired_goal, info) to the env"
    )
    return {"termination": "stored", "termination_note": note}


def _finite_pair(value: Any) -> bool:
    try:
        pair = np.asarray(value, np.float64)
    except (TypeError, ValueError):
        return False
    return pair.shape == (2,) and bool(np.isfinite(pair).all()) and pair[0] <= pair[1]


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


def time_limit(env: gym.Env) -> int | None:
    """The env's own episode length: its registered `max_episode_steps`, else an attribute of
    that name on the unwrapped env (bit flipping), else None (the env never truncates)."""
    spec_steps = env.spec.max_episode_steps if env.spec is not None else None
    limit = spec_steps or getattr(env.unwrapped, "max_episode_steps", None)
    return int(limit) if limit else None


def horizon_of(env: gym.Env) -> int:
    """The episode horizon T an env sets by itself: its time limit, or a clear error."""
    limit = time_limit(env)
    if limit is None:
        raise EnvSpecError(
            f"{_name(env)} has no time limit, so the episode horizon T is unknown; register it "
            "with max_episode_steps or pass --horizon T (config field horizon)"
        )
    return limit


def _horizon(env: gym.Env, horizon: int | None) -> tuple[int | None, int]:
    """(the env's own time limit or None, the horizon T). Above the time limit, episodes end
    at the limit (truncated) and are stored with their real length."""
    return time_limit(env), (int(horizon) if horizon is not None else horizon_of(env))


def _name(env: gym.Env) -> str:
    return env.spec.id if env.spec is not None else type(env.unwrapped).__name__

"""Start-up probes of a goal env's functions: reward range and success value, success
source, and whether `compute_terminated` is vectorised (the rule for that is replay's too,
in `hindsight.goal_functions`). Each returns plain values and a note for the start-up line;
`checks.inspect_goal_env` turns them into `GoalEnvInfo`."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from hindsight.envs.goal_env import Codec, success_source
from hindsight.goal_functions import DETECT_STEPS, RewardGap, TerminatedShapeError, answer_mode

PROBE_BATCH = 16
REWARD_CHECK_STEPS = 100
"""Random steps on which start-up compares the env's step rewards with compute_reward."""
SPARSE_VALUES = 2
"""A reward taking exactly this many values on the probe goals is sparse: fail and success."""


class ProbeError(ValueError):
    """A probe found a function unusable as it is; the message says the fix."""


def probe_goals(space: gym.Space, codec: Codec, rng_seed: int = 0) -> tuple[np.ndarray, ...]:
    """(goals, other goals, same goals + far offsets) in the env's own format, [B, ...] each.

    Goals come from the goal space; "far" goals are other samples, and for Boxes also the
    opposite corner or a point 100 units away, so that a sparse reward shows its fail value."""
    space.seed(rng_seed)
    goals = np.stack([np.asarray(space.sample()) for _ in range(PROBE_BATCH)])
    others = np.roll(goals, 1, axis=0)
    far = goals
    if codec.kind == "box" and isinstance(space, gym.spaces.Box):
        low = np.broadcast_to(space.low, space.shape).astype(np.float64)
        high = np.broadcast_to(space.high, space.shape).astype(np.float64)
        bounded = np.isfinite(low) & np.isfinite(high)
        with np.errstate(invalid="ignore"):  # inf - inf where unbounded: not selected
            mirrored = np.where(bounded, low + high - goals, goals + 100.0)
        far = codec.decode(codec.encode(mirrored.astype(space.dtype)))
    return goals, others, far


def probe_reward(
    compute_reward: Callable[..., Any], goals: tuple[np.ndarray, ...]
) -> tuple[tuple[float, float], float | None, int]:
    """(probed range, success value or None, number of distinct values) of `compute_reward`.

    The success value is the reward at achieved == desired when the reward is sparse (at
    two values, the one at the goal being the max); None for shaped rewards."""
    same_goals, others, far = goals
    at_goal = np.asarray(compute_reward(same_goals, same_goals, {}), np.float64).reshape(-1)
    away = np.concatenate(
        [
            np.asarray(compute_reward(same_goals, others, {}), np.float64).reshape(-1),
            np.asarray(compute_reward(same_goals, far, {}), np.float64).reshape(-1),
        ]
    )
    values = np.unique(np.concatenate([at_goal, away])) + 0.0  # no -0 in the start-up line
    probed = (float(values.min()), float(values.max()))
    sparse = values.size == SPARSE_VALUES and np.unique(at_goal).size == 1
    success = float(at_goal[0]) if sparse and at_goal[0] == probed[1] else None
    return probed, success, int(values.size)


def probe_success_source(env: gym.Env) -> str:
    """Reset and take one random step; the keys of the step's info decide: success is read
    from step info alone (a key that only reset reports would read as 0 at every step)."""
    env.reset(seed=0)
    env.action_space.seed(0)
    step_info = env.step(env.action_space.sample())[-1]
    return success_source(step_info)


def probe_step_rewards(
    env: gym.Env, layout: str, steps: int = REWARD_CHECK_STEPS
) -> tuple[str, bool]:
    """(the start-up line's reward check, whether the rewards differ): `steps` random steps
    from reset(seed=1), their step rewards against compute_reward(achieved goal after the
    step, desired goal before it), as replay recomputes them. A step that raises ends the
    probe there (training will meet the error and name it)."""
    achieved, desired, rewards, ends = [], [], [], []
    env.action_space.seed(1)
    try:
        obs, _ = env.reset(seed=1)
        for _ in range(steps):
            goal = np.asarray(obs["desired_goal"])
            obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
            achieved.append(np.asarray(obs["achieved_goal"]))
            desired.append(goal)
            rewards.append(float(reward))
            ends.append(bool(terminated))
            if terminated or truncated:
                obs, _ = env.reset()
    except Exception:  # the env's own error, met again and reported in training
        pass
    gap = RewardGap()
    if rewards:
        ag, dg = np.stack(achieved), np.stack(desired)
        if layout == "column":
            ag, dg = ag.reshape(-1, 1), dg.reshape(-1, 1)
        recomputed = np.asarray(env.unwrapped.compute_reward(ag, dg, {}), np.float64)  # type: ignore[attr-defined]
        gap.add(np.asarray(rewards), recomputed.reshape(-1), np.asarray(ends))
    note = gap.describe("random steps")
    if gap.differ:
        note += " (reward.residual says what replay does with the difference)"
    return note, gap.differ >= min(DETECT_STEPS, max(gap.steps, 1))


def probe_terminated(
    fn: Callable[..., Any], goals: tuple[np.ndarray, ...]
) -> tuple[str, str | None]:
    """("env" | "env_rowwise", warning) for a compute_terminated probed on a mixed batch:
    half the rows reach their goal, half do not (`goal_functions.answer_mode` decides)."""
    same, others, _ = goals
    half = PROBE_BATCH // 2
    achieved = np.concatenate([same[:half], others[half:]])
    desired = same
    try:
        batch = np.asarray(fn(achieved, desired, {}))
    except Exception as exc:
        raise ProbeError(
            f"compute_terminated failed on a batch of {PROBE_BATCH} goals ({type(exc).__name__}:"
            f" {exc}); it must accept arrays [B, goal_dim] and return [B] flags"
        ) from exc
    try:
        return answer_mode(fn, batch, achieved, desired, {})
    except TerminatedShapeError as exc:
        raise ProbeError(str(exc)) from exc

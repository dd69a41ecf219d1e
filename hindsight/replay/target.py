"""What each sample's TD target is made of: reward, termination and discount.

The learner's target is `reward + discount * V(next_observation, goal)`; this part decides
the three for the goal each sample carries. The reward is recomputed for that goal (the
env's own, `GoalReward`; rewards that replace or add to it are in `replay.rewards`), and the
discount is gamma^k for a bootstrap k steps ahead, or 0 where the goal's episode ended
(`TerminationRule`), so the learner never needs to know why. `OneStepTarget` is plain HER;
The n-step windows (`replay.window`) sum k rewards first or average the k-step targets.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from hindsight.replay.storage import EpisodeStorage

EnvReward = Callable[[np.ndarray, np.ndarray, Any], Any]
"""An env's compute_reward(achieved_goal [B, G], desired_goal [B, G], info) -> rewards [B]."""
TerminatedFn = Callable[[np.ndarray, np.ndarray, Any], Any]
"""compute_terminated(achieved_goal [B, G], desired_goal [B, G], info) -> flags [B]."""
ReachedFn = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""(achieved_goal, desired_goal) flat [B, G] -> [B] bool: the goal is reached (success)."""
GoalFn = Callable[[np.ndarray, np.ndarray, Any], Any]
"""One of the env's goal functions: fn(achieved_goal, desired_goal, info)."""


# The env's goal functions on replay's goals.


class FlatGoals(Protocol):
    """What `on_flat_goals` needs of the run's goal env (`envs.goal_env.FlatGoalEnv`)."""

    @property
    def goal_cast(self) -> np.dtype[Any] | None: ...

    def on_flat_goals(self, fn: GoalFn) -> GoalFn: ...


@dataclass(frozen=True)
class CastGoals:
    """An env goal function called on replay's float32 goal rows [B, G] cast to the env's own
    float dtype (Fetch: float64): for a goal space that is a flat float Box, the cast is all
    that decoding them means."""

    fn: GoalFn
    dtype: np.dtype[Any]

    def __call__(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any) -> Any:
        cast = self.dtype
        return self.fn(np.asarray(achieved_goal, cast), np.asarray(desired_goal, cast), info)


def on_flat_goals(env: FlatGoals, fn: GoalFn) -> GoalFn:
    """`fn` of the env (its compute_reward, compute_terminated) taking replay's flat goals: a
    plain cast when the env's goals allow it (`FlatGoalEnv.goal_cast`; every Fetch task), so
    the sampler calls the env directly, else through the goal env's codecs (one-hot and
    shaped goals, goals an env takes as a column)."""
    dtype = env.goal_cast
    return CastGoals(fn, dtype) if dtype is not None else env.on_flat_goals(fn)


# The reward.


class StepReward(Protocol):
    """(ag_t, ag_t+1, goal), each [N, goal_dim] -> float32 rewards [N], or [N, D] when
    `per_dimension` (one column per critic output)."""

    @property
    def per_dimension(self) -> bool: ...

    def __call__(
        self, achieved_goal: np.ndarray, next_achieved_goal: np.ndarray, goal: np.ndarray
    ) -> np.ndarray: ...


@dataclass(frozen=True)
class GoalReward:
    """The env's own compute_reward, earned on arrival: it reads the achieved goal of s_t+1."""

    compute_reward: EnvReward
    per_dimension = False

    def __call__(
        self, achieved_goal: np.ndarray, next_achieved_goal: np.ndarray, goal: np.ndarray
    ) -> np.ndarray:
        return np.asarray(self.compute_reward(next_achieved_goal, goal, {}), dtype=np.float32)


@dataclass(frozen=True)
class StepRewards:
    """The stored transitions (episode, step) [N] whose rewards replay computed for a goal."""

    episode: np.ndarray
    step: np.ndarray
    next_achieved: np.ndarray
    """[N, goal_dim] the achieved goal the reward was earned on (s_t+1)."""
    stored_goal: np.ndarray
    """[N, goal_dim] the goal the env rewarded the step for."""
    relabeled: np.ndarray


class Residual(Protocol):
    """Puts back what compute_reward leaves out of the env's step reward (`replay.residual`):
    rewards [N] replay computed for each sample's goal -> the rewards the learner sees."""

    in_force: bool
    """False while `apply` would return its rewards unchanged: the target skips it then."""

    def apply(self, reward: np.ndarray, storage: EpisodeStorage, at: StepRewards) -> np.ndarray: ...


# The termination.


class Termination(Protocol):
    """(next achieved goal, goal, stored flag, relabeled, stored success), each [N] or
    [N, goal_dim] -> terminated [N] for the goal each row carries."""

    def __call__(
        self,
        next_achieved: np.ndarray,
        goal: np.ndarray,
        stored: np.ndarray,
        relabeled: np.ndarray,
        stored_success: np.ndarray,
    ) -> np.ndarray: ...


class TerminationRule:
    """How a goal ends its sample's episode, by `mode`:

    - env / env_rowwise: the env's `compute_terminated` on flat goals (`terminated`; row by
      row when it is not vectorised, `termination.rowwise`);
    - success: the goal is reached (`reached`; declared `terminate_on_success`);
    - stored: a new goal never ends an episode (real goals keep their stored flag);
    - detect: `stored` until rollouts show that episodes end whenever they succeed, then
      `success` (an env that ends episodes on success but has no `compute_terminated`).

    Under every mode a stored end at an unsuccessful step (a crash, a fall) stays terminal:
    only the part of the stored flag that success explains belongs to the old goal
    (Stable-Baselines3 keeps the stored flag too). `termination.rule_for_env` builds the
    rule start-up decided."""

    def __init__(
        self,
        mode: str = "stored",
        terminated: TerminatedFn | None = None,
        reached: ReachedFn | None = None,
    ) -> None:
        if mode in ("env", "env_rowwise") and terminated is None:
            raise ValueError(f"termination {mode!r} needs a compute_terminated")
        if mode in ("success", "detect") and reached is None:
            raise ValueError(f"termination {mode!r} needs to know when a goal is reached")
        self.mode = mode
        self.terminated = terminated
        self.reached = reached
        self.counts = {"success_end": 0, "other_end": 0, "success_go_on": 0}
        """Detect mode: real steps that ended on success, ended otherwise, went on after one."""

    @property
    def active(self) -> str:
        """The rule in force now (detect resolves to success or stored)."""
        if self.mode != "detect":
            return self.mode
        c = self.counts
        # Ends for other reasons (crashes) are allowed: they keep their stored flag anyway.
        on_success = c["success_end"] > 0 and c["success_go_on"] == 0
        return "success" if on_success else "stored"

    def __call__(
        self,
        next_achieved: np.ndarray,
        goal: np.ndarray,
        stored: np.ndarray,
        relabeled: np.ndarray,
        stored_success: np.ndarray,
    ) -> np.ndarray:
        """terminated [B] for flat goals [B, goal_dim]. `stored` is the env's flag and
        `stored_success` the success of the same step, both under the real goal."""
        ended_otherwise = stored & ~stored_success
        return self.goal_terminated(next_achieved, goal, stored, relabeled) | ended_otherwise

    def goal_terminated(
        self, next_achieved: np.ndarray, goal: np.ndarray, stored: np.ndarray, relabeled: np.ndarray
    ) -> np.ndarray:
        """[B]: whether reaching `goal`'s state ends the episode, by the rule in force."""
        mode = self.active
        if mode in ("env", "env_rowwise"):
            done = np.asarray(self.terminated(next_achieved, goal, {}), np.bool_)  # type: ignore[misc]
            if done.ndim == 0:  # a continuing task's constant answer (Fetch returns False)
                return np.full(stored.shape, bool(done))
            return done.reshape(stored.shape)
        if mode == "success":
            return self.reached(next_achieved, goal)  # type: ignore[misc]
        return stored & ~relabeled

    def observe(
        self, terminated: np.ndarray, success: np.ndarray, length: np.ndarray
    ) -> str | None:
        """Count new episodes ([E, T] flags, [E] lengths); a message when the rule changes."""
        if self.mode != "detect":
            return None
        before = self.active
        real = np.arange(terminated.shape[1])[None, :] < length[:, None]
        ended, won = terminated & real, (success > 0.5) & real
        self.counts["success_end"] += int((ended & won).sum())
        self.counts["other_end"] += int((ended & ~won).sum())
        self.counts["success_go_on"] += int((won & ~ended).sum())
        after = self.active
        if after == before:
            return None
        if after == "success":
            return (
                "termination detected from rollouts: episodes end whenever they succeed, so "
                "relabeled transitions now terminate when they reach their goal"
            )
        return (
            "termination detected from rollouts: an episode went on after success, so "
            "reaching a relabeled goal no longer ends its transition"
        )

    def added(self, storage: EpisodeStorage, rows: np.ndarray) -> str | None:
        """Storage just wrote episodes into `rows`: count them (detect mode learns from
        them, through the sampler); a message when the rule in force changes."""
        return self.observe(storage.terminated[rows], storage.success[rows], storage.length[rows])

    def state_dict(self) -> dict[str, Any]:
        return dict(self.counts)

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.counts.update({k: int(v) for k, v in state.items()})


# The target.


@dataclass(frozen=True)
class Target:
    """The target fields of a `TransitionBatch` for B samples (K bootstrap points: lambda)."""

    reward: np.ndarray
    """[B] float32, or [B, D] per reward dimension."""
    next_observation: np.ndarray
    """[B, obs_dim], or [B, K, obs_dim]."""
    discount: np.ndarray
    """[B] float32, or [B, K]."""
    terminated: np.ndarray
    """[B] bool: the window ended for the sample's goal."""
    next_steps: np.ndarray
    """[B] or [B, K]: the steps of the states it bootstraps from (their stacks are read)."""


class TargetPart(Protocol):
    def __call__(
        self,
        storage: EpisodeStorage,
        episode: np.ndarray,
        step: np.ndarray,
        rows: np.ndarray,
        goal: np.ndarray,
        relabeled: np.ndarray,
        rng: np.random.Generator,
    ) -> Target:
        """The target of samples (episode, step) [B] under `goal` [B, goal_dim]; `rows`
        [B, 2, width] are their packed states s_t and s_t+1, gathered by the sampler."""
        ...


def check_gamma(gamma: float) -> None:
    if not 0.0 < gamma <= 1.0:
        raise ValueError(f"gamma must be in (0, 1], got {gamma}")


def terminated_at(
    termination: Termination,
    storage: EpisodeStorage,
    episode: np.ndarray,
    step: np.ndarray,
    next_achieved: np.ndarray,
    goal: np.ndarray,
    relabeled: np.ndarray,
) -> np.ndarray:
    """[N] whether reaching `next_achieved` after (episode, step) [N] ends it for `goal`,
    from the step's stored flag and success under the real goal."""
    stored = storage.terminated[episode, step]
    success = storage.success[episode, step] > 0.5
    done = termination(next_achieved, goal, stored, relabeled, success)
    return np.asarray(done, np.bool_).reshape(stored.shape)


@dataclass(frozen=True)
class OneStepTarget:
    """r(ag_t+1, goal) + gamma V(s_t+1), the discount 0 where the goal's episode ended."""

    reward: StepReward
    gamma: float
    termination: Termination = field(default_factory=TerminationRule)
    residual: Residual | None = None
    """What compute_reward leaves out of the env's reward, put back (scalar rewards only)."""

    def __post_init__(self) -> None:
        check_gamma(self.gamma)

    def __call__(
        self,
        storage: EpisodeStorage,
        episode: np.ndarray,
        step: np.ndarray,
        rows: np.ndarray,
        goal: np.ndarray,
        relabeled: np.ndarray,
        rng: np.random.Generator,
    ) -> Target:
        cols, B = storage.columns, episode.shape[0]
        # The reward of (s_t, a_t, s_{t+1}) is earned on arrival: the achieved goal of s_{t+1}.
        achieved = rows[:, 0, cols["achieved_goal"]]
        next_achieved = rows[:, 1, cols["achieved_goal"]]
        reward = self.reward(achieved, next_achieved, goal).reshape(B, -1)
        if self.residual is not None and self.residual.in_force:
            stored_goal = rows[:, 0, cols["desired_goal"]]
            at = StepRewards(episode, step, next_achieved, stored_goal, relabeled)
            reward = self.residual.apply(reward.reshape(B), storage, at).reshape(B, 1)
        terminated = terminated_at(
            self.termination, storage, episode, step, next_achieved, goal, relabeled
        )
        return Target(
            reward=reward if self.reward.per_dimension else reward.reshape(B),
            next_observation=rows[:, 1, cols["observation"]],
            discount=np.where(terminated, 0.0, self.gamma).astype(np.float32),
            terminated=terminated,
            next_steps=step + 1,
        )

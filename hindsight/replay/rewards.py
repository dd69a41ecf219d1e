"""The rewards of sampled transitions, computed at sample time for the goal each carries.

The target part asks a `StepReward` for the rewards of steps ag_t -> ag_t+1 under a goal: the
env's own (`GoalReward`), one that replaces or adds to it (`TransitionReward`), or one reward
per goal dimension (`VectorReward`); a `Residual` puts back what compute_reward leaves out of
the env's step reward (`replay.residual`). The replacements need more than
`compute_reward(next_achieved_goal, goal)`: the paper's shaped reward (section 4.4) compares
the achieved goal before and after the step, and the count bonus (the "DDPG + count-based
exploration" baseline of section 4.2) depends on visit counts gathered from stored episodes.
Because the sampler calls them with the goal it chose, relabeled transitions get the reward of
their new goal, as HER requires. The range of those rewards (for TD-target clips) is decided
here too (`trained_reward_range`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from hindsight.config import RewardConfig
from hindsight.goal_functions import EnvReward
from hindsight.replay.storage import EpisodeStorage
from hindsight.replay.vector_reward import VectorRewardFn
from hindsight.types import GoalEnvInfo


class StepReward(Protocol):
    """(ag_t, ag_t+1, goal), each [N, goal_dim] -> float32 rewards [N], or [N, D] when
    `per_dimension` (one column per critic output)."""

    @property
    def per_dimension(self) -> bool: ...

    def __call__(
        self, achieved_goal: np.ndarray, next_achieved_goal: np.ndarray, goal: np.ndarray
    ) -> np.ndarray: ...


@dataclasses.dataclass(frozen=True)
class GoalReward:
    """The env's own compute_reward, earned on arrival: it reads the achieved goal of s_t+1."""

    compute_reward: EnvReward
    per_dimension = False

    def __call__(
        self, achieved_goal: np.ndarray, next_achieved_goal: np.ndarray, goal: np.ndarray
    ) -> np.ndarray:
        return np.asarray(self.compute_reward(next_achieved_goal, goal, {}), dtype=np.float32)


@dataclasses.dataclass(frozen=True)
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


TransitionRewardFn = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
"""(achieved goal of s_t, achieved goal of s_t+1, goal), each [B, goal_dim] -> rewards [B]."""


@dataclasses.dataclass(frozen=True)
class TransitionReward:
    """A reward that also reads ag_t: the paper's shaped reward, a count bonus (`SampleReward`)."""

    reward: TransitionRewardFn
    per_dimension = False

    def __call__(
        self, achieved_goal: np.ndarray, next_achieved_goal: np.ndarray, goal: np.ndarray
    ) -> np.ndarray:
        return np.asarray(self.reward(achieved_goal, next_achieved_goal, goal), np.float32)


@dataclasses.dataclass(frozen=True)
class VectorReward:
    """D rewards per step (replay.reward_mode per_dimension, `replay.vector_reward`)."""

    reward: VectorRewardFn
    per_dimension = True

    def __call__(
        self, achieved_goal: np.ndarray, next_achieved_goal: np.ndarray, goal: np.ndarray
    ) -> np.ndarray:
        return np.asarray(self.reward(next_achieved_goal, goal, {}), np.float32)


def step_reward(
    compute_reward: EnvReward,
    transition: TransitionRewardFn | None = None,
    vector: VectorRewardFn | None = None,
) -> StepReward:
    """The run's reward: per dimension if given, else the transition reward, else the env's."""
    if vector is not None:
        return VectorReward(vector)
    if transition is not None:
        return TransitionReward(transition)
    return GoalReward(compute_reward)


def shaped_reward(
    achieved_goal: np.ndarray,
    next_achieved_goal: np.ndarray,
    goal: np.ndarray,
    lam: float,
    p: float,
) -> np.ndarray:
    """Paper section 4.4: r = lam * |g - ag_t|^p - |g - ag_t+1|^p, each [B, goal_dim] -> [B].

    lam = 1 makes it a difference of potentials (progress towards g); lam = 0 is minus the
    distance after the step.
    """
    before = np.linalg.norm(goal - achieved_goal, axis=-1) ** p
    after = np.linalg.norm(goal - next_achieved_goal, axis=-1) ** p
    return (lam * before - after).astype(np.float32)


class CountBonus:
    """Exploration bonus beta / sqrt(N(cell)) on the next achieved goal's discretised cell.

    The bonus form is MBIE-EB's (Strehl and Littman, "An analysis of model-based interval
    estimation for Markov decision processes", 2008); the counts are over a discretisation of
    the state hashed into a fixed table, as in Tang et al., "#Exploration" (NeurIPS 2017). Per
    the HER paper (section 4.2), the discretised part of the state is the object position,
    which on the Fetch object tasks is exactly the achieved goal, so this works for any goal
    env. Hash collisions only merge counts (a smaller bonus); with 2^20 slots they are rare.
    """

    _PRIMES = np.array([73856093, 19349663, 83492791, 2654435761, 97531, 15485863], np.int64)

    def __init__(self, beta: float, cell: float, table_bits: int = 20) -> None:
        self.beta = beta
        self.cell = cell
        self.counts = np.zeros(1 << table_bits, np.int64)

    def slots(self, achieved_goal: np.ndarray) -> np.ndarray:
        """Table slots [B] of goals [B, goal_dim] (spatial hashing of the integer cells)."""
        cells = np.floor(achieved_goal / self.cell).astype(np.int64)
        primes = np.resize(self._PRIMES, cells.shape[-1])
        mixed = np.bitwise_xor.reduce(cells * primes, axis=-1)
        return np.mod(mixed, self.counts.shape[0])

    def observe(self, achieved_goal: np.ndarray, length: np.ndarray) -> None:
        """Count the states reached by each real step, s_1..s_length, of new episodes whose
        achieved goals are `achieved_goal` [E, T+1, goal_dim] and lengths `length` [E]."""
        T = achieved_goal.shape[1] - 1
        real = np.arange(1, T + 1)[None, :] <= length[:, None]  # [E, T]
        np.add.at(self.counts, self.slots(achieved_goal[:, 1:][real]), 1)

    def __call__(self, next_achieved_goal: np.ndarray) -> np.ndarray:
        visits = np.maximum(self.counts[self.slots(next_achieved_goal)], 1)
        return (self.beta / np.sqrt(visits)).astype(np.float32)

    def state_dict(self) -> dict[str, np.ndarray]:
        """Only the visited slots: a few thousand cells, not the whole 2^20 table."""
        slots = np.flatnonzero(self.counts)
        return {"slots": slots, "counts": self.counts[slots]}

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:
        self.counts[:] = 0
        self.counts[np.asarray(state["slots"])] = np.asarray(state["counts"])


class SampleReward:
    """The sampler's transition reward: (ag_t, ag_t+1, goal) -> [B], from a `RewardConfig`."""

    def __init__(self, config: RewardConfig, compute_reward: EnvReward) -> None:
        self.config = config
        self.compute_reward = compute_reward
        self.bonus = (
            CountBonus(config.count_bonus, config.count_cell) if config.count_bonus > 0 else None
        )

    def added(self, storage: EpisodeStorage, rows: np.ndarray) -> None:
        """Storage just wrote episodes into `rows` (the sampler passes each add on): they
        feed the visit counts."""
        if self.bonus is not None:
            self.bonus.observe(storage.achieved_goal[rows], storage.length[rows])

    def state_dict(self) -> dict[str, Any]:
        """Visit counts, so a resumed run keeps its exploration bonus (shaping is stateless)."""
        return {"count_bonus": self.bonus.state_dict() if self.bonus is not None else None}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if self.bonus is not None and state.get("count_bonus") is not None:
            self.bonus.load_state_dict(state["count_bonus"])

    def __call__(
        self, achieved_goal: np.ndarray, next_achieved_goal: np.ndarray, goal: np.ndarray
    ) -> np.ndarray:
        cfg = self.config
        if cfg.kind == "shaped":
            reward = shaped_reward(
                achieved_goal, next_achieved_goal, goal, cfg.shaped_lambda, cfg.shaped_p
            )
        else:
            reward = np.asarray(self.compute_reward(next_achieved_goal, goal, {}), np.float32)
        if self.bonus is not None:
            reward = reward + self.bonus(next_achieved_goal)
        return reward


def build_sample_reward(config: RewardConfig, compute_reward: EnvReward) -> SampleReward | None:
    """None when the env's own reward is used unchanged (the sampler's default path)."""
    if config.kind == "env" and config.count_bonus == 0:
        return None
    return SampleReward(config, compute_reward)


def trained_reward_range(config: RewardConfig, info: GoalEnvInfo) -> GoalEnvInfo:
    """`info` with the range of the rewards the learner is trained on, for TD-target clips:
    the env's as start-up found it, unless `config` replaces or adds to the env's reward."""
    if config.kind == "env" and config.count_bonus == 0:
        return info
    low_high, note = sample_reward_range(config, info.reward_range, info.goal_diameter)
    return dataclasses.replace(info, reward_range=low_high, reward_note=note)


def sample_reward_range(
    config: RewardConfig, env_range: tuple[float, float] | None, goal_diameter: float | None
) -> tuple[tuple[float, float] | None, str]:
    """(range of the rewards the sampler hands out, how it was found), for TD-target clips.

    Shaped rewards lie in [-D^p, lam * D^p] for goals at most D apart (unknown on an unbounded
    goal space); the count bonus beta / sqrt(N), N >= 1, adds [0, beta]."""
    low_high, note = env_range, "the env's compute_reward"
    if config.kind == "shaped":
        if goal_diameter is None:
            return None, (
                "shaped reward on an unbounded goal space: its range is unknown, so TD targets "
                "are not clipped"
            )
        reach = goal_diameter**config.shaped_p
        low_high = (-reach, config.shaped_lambda * reach)
        note = f"shaped reward, goals at most {goal_diameter:g} apart"
    if low_high is not None and config.count_bonus > 0:
        low_high = (low_high[0], low_high[1] + config.count_bonus)
        note += f", plus count bonus up to {config.count_bonus:g}"
    return low_high, note

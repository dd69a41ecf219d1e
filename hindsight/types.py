"""The values that travel between the parts of a run, and the protocols of those parts.

Data flows one way: env -> rollout (an `Actor` and an `Exploration`) -> `EpisodeBatch` ->
storage -> sampler -> `TransitionBatch` -> learner (`hindsight.algos.kinds`) -> metrics.
This module imports nothing else from the package (and no torch), so every part can depend
on it alone.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np


@dataclass(frozen=True)
class GoalEnvInfo:
    """What storage and learners need to know about a goal env, and what the start-up
    checks decided about it (shown in the start-up line and written to env.json)."""

    obs_dim: int
    goal_dim: int
    action_dim: int
    horizon: int
    action_low: np.ndarray
    action_high: np.ndarray
    discrete_actions: int | None
    """Number of discrete actions, or None for a Box action space."""
    reward_range: tuple[float, float] | None = None
    """[low, high] of the rewards the learner is trained on (the env's, or shaped, plus any
    count bonus); None when unknown: TD targets are then not clipped."""
    reward_note: str = ""
    """How `reward_range` was found (probed, declared, or why it is unknown)."""
    success_reward: float | None = None
    """The reward value that means success, for a sparse compute_reward; else None."""
    success_source: str = "is_success"
    """Where success is read: info "is_success", info "success", or "reward"."""
    termination: str = "env"
    """How replay decides `terminated` for a goal: env (compute_terminated), env_rowwise (the
    same, called per row), success (reaching the goal ends the episode), stored (the stored
    flag for real goals; a new goal never ends one), detect (stored until rollouts show that
    episodes end whenever they succeed, then success). Under every rule a stored end at an
    unsuccessful step (a crash) stays terminal for any goal."""
    termination_note: str = ""
    reward_check: str = ""
    """How the env's step rewards compared with compute_reward on random steps at start-up
    (`replay.residual`)."""
    step_rewards_differ: bool = False
    """They differed there: reward.residual detect puts the difference back from the start."""
    time_limit: int | None = None
    """The env's own time limit, if it has one."""
    observation_encoding: str = ""
    goal_encoding: str = ""
    goal_diameter: float | None = None
    """Largest distance between two encoded goals (bounds shaped rewards); None: unbounded."""
    goal_layout: str = "rows"
    """How goal batches reach the env's compute_reward and compute_terminated: rows, [B,
    *goal_shape] (gymnasium-robotics); column, [B, 1] for goals of one value (SB3's
    BitFlippingEnv with discrete_obs_space). Probed at start-up."""
    entry_spaces: dict[str, dict[str, Any]] | None = None
    """The env's own space of each observation entry as JSON data (`envs.spaces.space_spec`),
    so a loaded policy encodes raw observations as training did; None: not recorded (older
    checkpoints, hand-built infos), observations are then taken as flat already."""

    def action_to_env(self, u: np.ndarray) -> np.ndarray:
        """Policy outputs -> env actions [B, action_dim] float32: [-1, 1] units are scaled to
        [low, high] for a Box space; discrete action indices pass unchanged."""
        if self.discrete_actions is not None:
            return np.asarray(u, np.float32)
        center = (self.action_high + self.action_low) / 2.0
        scale = (self.action_high - self.action_low) / 2.0
        return (center + scale * u).astype(np.float32)


@dataclass
class EpisodeBatch:
    """Whole episodes as collected by the rollout. Shapes for E episodes, horizon T:

    observation [E, T+1, obs_dim], achieved_goal [E, T+1, goal_dim],
    desired_goal [E, T, goal_dim], action [E, T, action_dim],
    success [E, T] (info["is_success"] after step t), terminated [E, T],
    length [E]: real steps of each episode (< T when it terminated early; rows past it are
    padding that sampling never reads), reward [E, T]: the env's own step reward (None: not
    recorded; replay then only has the rewards it recomputes).
    """

    observation: np.ndarray
    achieved_goal: np.ndarray
    desired_goal: np.ndarray
    action: np.ndarray
    success: np.ndarray
    terminated: np.ndarray
    length: np.ndarray
    reward: np.ndarray | None = None

    @property
    def num_episodes(self) -> int:
        return int(self.length.shape[0])

    @property
    def num_steps(self) -> int:
        return int(self.length.sum())


@dataclass
class SequenceWindow:
    """S windows of consecutive steps of stored episodes, for a recurrent encoder (R2D2-style
    burn-in). Window i covers steps start_i - burn_in .. start_i + L of one episode
    (W = burn_in + L + 1 positions); its L rows of the batch are the transitions at steps
    start_i .. start_i + L - 1, whose next observations are positions burn_in + 1 .. W - 1."""

    observation: np.ndarray
    """[S, W, obs_dim]; positions before the episode start or past its end repeat the
    nearest real observation (the hidden state ignores the former, the loss the latter)."""
    started: np.ndarray
    """[S, W] bool: the position is at or after its episode's first step; before it the
    hidden state stays zero, as in a rollout that has not begun."""
    valid: np.ndarray
    """[S * L] bool: the row is a real transition (rows before the episode start or at and
    past its end are padding that no loss may see)."""
    burn_in: int
    """Leading positions that only warm the hidden state (no gradient, no loss)."""


@dataclass(frozen=True)
class TransitionBatch:
    """A minibatch for a learner. B rows; `goal` is the (maybe relabeled) desired goal.
    Frozen: the sampler builds it whole; a changed copy is `dataclasses.replace(batch, ...)`.

    The learner's TD target is `reward + discount * V(next_observation, goal)`: the discount
    arrives as data (gamma^n for a pair n steps apart, 0 where the goal's episode ended), so
    no learner needs to know how far apart the pair is or why it stopped.

    Replay options widen three fields, still without telling the learner why:
    `reward` [B, D] gives one reward per critic output; `next_observation` [B, K, obs_dim]
    with `discount` [B, K] asks for the target `reward + sum_k discount_k V(next_k, goal)`
    (lambda-returns bootstrap at every k of the window); `weight` scales each sample's loss.
    """

    observation: np.ndarray  # [B, obs_dim]
    goal: np.ndarray  # [B, goal_dim]
    action: np.ndarray  # [B, action_dim]
    reward: np.ndarray  # [B] float32, or [B, D] for D reward dimensions
    next_observation: np.ndarray  # [B, obs_dim], or [B, K, obs_dim] for K bootstrap points
    discount: np.ndarray  # [B] float32, or [B, K]
    terminated: np.ndarray  # [B] bool: a true terminal for `goal` (never a time limit)
    relabeled: np.ndarray  # [B] bool
    weight: np.ndarray | None = None
    """[B] float32 importance weights of the per-sample losses; None: all ones."""
    transition: np.ndarray | None = None
    """[B] int64 ids of the stored transitions (priority updates); None: not prioritised."""
    history: np.ndarray | None = None
    """[B, N-1, obs_dim] the N-1 observations before `observation`, oldest first, when the
    sampler stacks N (encoder.stack); steps before the episode start repeat its first one."""
    next_history: np.ndarray | None = None
    """The same for the state the target bootstraps from (`next_observation`: s_t+k of an
    n-step window of k steps); [B, K, N-1, obs_dim] for K bootstrap points."""
    sequence: SequenceWindow | None = None
    """When the sampler draws sequences (encoder.kind = gru): the observation windows that
    the rows come from; row i * L + j is step j of sequence i."""

    def __len__(self) -> int:
        return int(self.reward.shape[0])


@dataclass
class RolloutStats:
    """Per-episode figures of a batch of episodes, each [E]."""

    success: np.ndarray
    """info["is_success"] at each episode's last real step (the paper's test success)."""
    returns: np.ndarray
    lengths: np.ndarray

    @property
    def success_rate(self) -> float:
        return float(np.mean(self.success, dtype=np.float64))

    @property
    def mean_return(self) -> float:
        return float(np.mean(self.returns, dtype=np.float64))

    @classmethod
    def concat(cls, parts: Sequence[RolloutStats], limit: int) -> RolloutStats:
        return cls(
            *(
                np.concatenate([getattr(p, k) for p in parts])[:limit]
                for k in ("success", "returns", "lengths")
            )
        )


@dataclass
class Run:
    """What `train` returns: where the outputs are and how the run ended."""

    out: Path
    env_steps: int
    final_success_rate: float
    best_success_rate: float
    history: list[dict[str, float]] = field(default_factory=list)
    """The epochs this call trained (empty when a resumed run had nothing left to do)."""
    untrained: str = ""
    """Why this call trained nothing (budget or time limit already spent); else empty."""


class Acting(Protocol):
    """Anything that picks actions for a batch of (observation, goal) rows: all that a rollout,
    an evaluation or an exploration asks of a policy, so a scripted policy can be one."""

    def act(self, observation: np.ndarray, goal: np.ndarray) -> np.ndarray: ...


class Actor(Acting, Protocol):
    """A learned policy that acts: deterministic outputs for a batch of (observation, goal)
    rows, in [-1, 1] units for Box actions (`GoalEnvInfo.action_to_env` scales them) or as
    action indices [B, 1] for discrete ones. `state_dict` holds its weights and normaliser."""

    def state_dict(self) -> dict[str, Any]: ...

    def load_state_dict(self, state: dict[str, Any]) -> None: ...

    def snapshot(self) -> Actor:
        """A detached CPU copy (weights and normaliser) that pickles to another process."""
        ...


@runtime_checkable
class EpisodicActor(Actor, Protocol):
    """An actor with per-env memory (a stack of past observations, a hidden state): the
    rollout calls `begin_episodes(mask)` [E] when the masked envs start an episode."""

    def begin_episodes(self, mask: np.ndarray) -> None: ...


class StochasticActor(Actor, Protocol):
    """An actor whose exploration is its own distribution (SAC)."""

    def sample(
        self, observation: np.ndarray, goal: np.ndarray, rng: np.random.Generator
    ) -> np.ndarray: ...


class Exploration(Protocol):
    """Turns an actor's choices into exploring ones. The rollout calls `select` once per step
    for all envs and `reset` when episodes start (`mask` [E]: the envs whose episode does)."""

    def select(
        self, actor: Any, observation: np.ndarray, goal: np.ndarray, rng: np.random.Generator
    ) -> np.ndarray: ...

    def reset(self, mask: np.ndarray) -> None: ...

    def metrics(self) -> dict[str, float]: ...

    def state_dict(self) -> dict[str, Any]: ...

    def load_state_dict(self, state: dict[str, Any]) -> None: ...


class InputStatistics(Protocol):
    """The learner's running input statistics, summed across ranks as flat vectors."""

    def local_stats(self, observation: np.ndarray, goal: np.ndarray) -> np.ndarray: ...

    def merge(self, stats: np.ndarray) -> None: ...


class Reducer(Protocol):
    """How a rank combines its numbers with the other ranks' (identity in one process)."""

    rank: int
    world_size: int

    def average_gradients(self, params: Sequence[Any]) -> None: ...

    def sum_stats(self, stats: np.ndarray) -> np.ndarray: ...

    def mean(self, value: float) -> float: ...

    def broadcast_state(self, state: dict[str, Any]) -> dict[str, Any]: ...


class LocalReducer:
    """One process: nothing to reduce."""

    rank = 0
    world_size = 1

    def average_gradients(self, params: Sequence[Any]) -> None:
        return None

    def sum_stats(self, stats: np.ndarray) -> np.ndarray:
        return stats

    def mean(self, value: float) -> float:
        return value

    def broadcast_state(self, state: dict[str, Any]) -> dict[str, Any]:
        return state

"""What a minibatch draws when a replay option changes it.

The paper's draw is uniform over all stored transitions (`relabel.UniformDraw`). The options
change only this part: prioritised replay draws by TD error (`PrioritisedDraw`), a fresh
share comes from the newest episodes (`FreshDraw`), a moved share from episodes whose
achieved goal moved (`MovementDraw`), and a recurrent encoder draws windows of
consecutive steps (`SequenceDraw`). Each draw takes an explicit generator and reads storage
without changing it; only the priorities learn, from the learner's TD errors.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from hindsight.config import ReplayConfig
from hindsight.replay.movement import draw_by_movement, episode_movement
from hindsight.replay.priority import TransitionPriorities
from hindsight.replay.relabel import Draw, Drawn, UniformDraw, sample_steps
from hindsight.replay.sequence import draw_sequences
from hindsight.replay.storage import EpisodeStorage


class PrioritisedDraw:
    """Transitions drawn by priority (`priority.TransitionPriorities`), with importance
    weights. The priorities are built when the storage's size is first known (its first
    `added`), from a checkpoint's if one was loaded."""

    def __init__(
        self,
        alpha: float,
        beta: float,
        eps: float,
        beta_final: float | None = None,
        anneal_updates: int = 0,
    ) -> None:
        """`anneal_updates`: the run's length in updates, over which beta is annealed."""
        self.alpha, self.beta, self.eps = alpha, beta, eps
        self.beta_final, self.anneal_updates = beta_final, anneal_updates
        self.priorities: TransitionPriorities | None = None
        self._restored: dict[str, Any] | None = None
        """Checkpointed priorities waiting for the storage's size (`load_state_dict`)."""

    @classmethod
    def from_config(cls, replay: ReplayConfig, planned_updates: int) -> PrioritisedDraw:
        r = replay
        return cls(
            r.priority_alpha,
            r.priority_beta,
            r.priority_eps,
            r.priority_beta_final,
            planned_updates,
        )

    def added(self, storage: EpisodeStorage, rows: np.ndarray) -> None:
        """Storage just wrote episodes into `rows`: they enter at the largest priority."""
        if (
            self.priorities is None
            or self.priorities.tree.size != storage.capacity * storage.horizon
        ):
            self.priorities = TransitionPriorities(
                storage.capacity,
                storage.horizon,
                self.alpha,
                self.beta,
                self.eps,
                beta_final=self.beta_final,
                anneal_updates=self.anneal_updates,
            )
            if self._restored is not None:  # the checkpoint's priorities, then the new rows
                self.priorities.load_state_dict(self._restored)
                self._restored = None
            else:  # a storage restored without priorities: its episodes start at priority 1
                rows = np.arange(storage.size)
        self.priorities.added(rows, storage.length[rows])

    def update(self, transition: np.ndarray, td_error: np.ndarray) -> None:
        """New priorities of the transitions (leaf ids) from the learner's TD errors."""
        if self.priorities is not None:
            self.priorities.update(transition, td_error)

    def state_dict(self) -> dict[str, Any]:
        if self.priorities is not None:
            return {"priorities": self.priorities.state_dict()}
        return {} if self._restored is None else {"priorities": self._restored}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Put back when the storage next adds episodes (its size is known then), so a resumed
        run draws from the same distribution it left."""
        self._restored = state.get("priorities")
        self.priorities = None

    def __call__(self, storage: EpisodeStorage, batch_size: int, rng: np.random.Generator) -> Drawn:
        if self.priorities is None:  # built from the checkpoint's, or all at priority 1
            self.added(storage, np.arange(0))
        assert self.priorities is not None
        episode, step, weight = self.priorities.sample(batch_size, storage.num_transitions, rng)
        return Drawn(episode, step, weight, episode * storage.horizon + step)


@dataclass(frozen=True)
class FreshDraw:
    """round(fraction * B) of each batch uniform over the `episodes` newest episodes, with
    weight 1; the rest from the `rest` draw (uniform or prioritised), first."""

    rest: Draw
    fraction: float
    episodes: int

    def __call__(self, storage: EpisodeStorage, batch_size: int, rng: np.random.Generator) -> Drawn:
        fresh = int(round(self.fraction * batch_size))
        drawn = self.rest(storage, batch_size - fresh, rng)
        if not fresh:
            return drawn
        count = min(self.episodes, storage.size)
        newest = (storage.next_index - 1 - np.arange(count)) % storage.capacity
        local, fresh_step = sample_steps(storage.length[newest], fresh, rng)
        episode = np.concatenate([drawn.episode, newest[local]])
        step = np.concatenate([drawn.step, fresh_step])
        if drawn.weight is None:
            return Drawn(episode, step)
        weight = np.concatenate([drawn.weight, np.ones(fresh, np.float32)])
        return Drawn(episode, step, weight, episode * storage.horizon + step)


class MovementDraw:
    """round(share * B) of each batch from episodes in proportion to how far their achieved
    goal moved (`replay.movement`), the rest from the `rest` draw, first. Each episode's
    movement is computed once, when storage writes it; after a resume it is rebuilt from the
    storage itself, so checkpoints carry nothing of it."""

    def __init__(self, rest: Draw, share: float, clip: float) -> None:
        self.rest, self.share, self.clip = rest, share, clip
        self.movement: np.ndarray | None = None
        """[capacity] per storage row; built on first use."""

    def added(self, storage: EpisodeStorage, rows: np.ndarray) -> None:
        """Movement of the episodes just written to `rows` (of every stored row on first use)."""
        if self.movement is None or self.movement.shape[0] != storage.capacity:
            self.movement = np.zeros(storage.capacity, np.float64)
            rows = np.arange(storage.size)
        self.movement[rows] = episode_movement(
            storage.achieved_goal[rows], storage.length[rows], self.clip
        )

    def __call__(self, storage: EpisodeStorage, batch_size: int, rng: np.random.Generator) -> Drawn:
        moved = int(round(self.share * batch_size))
        drawn = self.rest(storage, batch_size - moved, rng)
        if not moved:
            return drawn
        if self.movement is None or self.movement.shape[0] != storage.capacity:
            self.added(storage, np.arange(0))
        assert self.movement is not None
        size = storage.size
        episode, step = draw_by_movement(self.movement[:size], storage.length[:size], moved, rng)
        return Drawn(np.concatenate([drawn.episode, episode]), np.concatenate([drawn.step, step]))


@dataclass(frozen=True)
class SequenceDraw:
    """ceil(B / length) windows of `length` consecutive steps after `burn_in` warm-up steps
    (`replay.sequence`, for encoder.kind = gru); the batch holds every row of every window."""

    length: int
    burn_in: int

    def __call__(self, storage: EpisodeStorage, batch_size: int, rng: np.random.Generator) -> Drawn:
        episode, step, window = draw_sequences(storage, batch_size, self.length, self.burn_in, rng)
        return Drawn(episode, step, sequence=window)


class DrawParts(NamedTuple):
    draw: Draw
    """The run's draw, composed."""
    prioritised: PrioritisedDraw | None
    """Its prioritised part, if any: the sampler passes storage adds, TD errors and
    checkpoints to it."""
    movement: MovementDraw | None
    """Its movement part, if any: the sampler passes storage adds to it."""


def draw_for(
    replay: ReplayConfig,
    sequence: tuple[int, int] | None = None,
    fresh_episodes: int = 1,
    planned_updates: int = 0,
) -> DrawParts:
    """The run's draw and its stateful parts. `sequence` is (length, burn_in) for a recurrent
    encoder, whose windows the config validator allows only with uniform one-step replay."""
    if sequence is not None:
        return DrawParts(SequenceDraw(*sequence), None, None)
    prioritised = (
        PrioritisedDraw.from_config(replay, planned_updates) if replay.prioritized else None
    )
    draw: Draw = prioritised or UniformDraw()
    movement = None
    if replay.movement_share > 0:
        draw = movement = MovementDraw(draw, replay.movement_share, replay.movement_clip)
    if replay.fresh_frac > 0:
        draw = FreshDraw(draw, replay.fresh_frac, max(1, fresh_episodes))
    return DrawParts(draw, prioritised, movement)

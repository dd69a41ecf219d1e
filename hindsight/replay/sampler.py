"""The HER sampler: three parts composed, one minibatch at a time.

1. what to draw: which stored transitions, uniform by default (`relabel.UniformDraw`; the
   replay options' draws are in `replay.draw`);
2. which goal (`relabel.HindsightGoals`): the sample's own or, with HER's probability, a
   hindsight one;
3. what the target is made of (`replay.target`): reward, termination, discount and bootstrap
   state for that goal, one step ahead or over a window (`replay.window`).

`hindsight.training.parts` builds the parts from the run's config; a replay option changes one
part. Sampling has no side effects on storage, and every random draw comes from the generator
passed in, in the order above. The parts that learn from stored episodes (priorities,
movement, a detected termination rule, visit counts) hear of each add through `added`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np

from hindsight.replay.draw import MovementDraw, PrioritisedDraw
from hindsight.replay.relabel import Draw, HindsightGoals, UniformDraw, draw_within
from hindsight.replay.stack import ObservationStack
from hindsight.replay.storage import EpisodeStorage
from hindsight.replay.target import TargetPart
from hindsight.types import TransitionBatch

_PAIR = np.arange(2)


class LearnsFromAdds(Protocol):
    def added(self, storage: EpisodeStorage, rows: np.ndarray) -> str | None:
        """Storage just wrote episodes into `rows`; a message when what this part decided
        from them changes (a detected termination rule), else None."""
        ...


class HerSampler:
    """Draws relabeled minibatches from an `EpisodeStorage`.

    `stack` adds the observations before each sample's states (encoder.stack). `prioritised`
    is the prioritised draw inside `draw`, if there is one: storage adds, the learner's TD
    errors and checkpoints reach it through `added`, `update_priorities` and `state_dict`.
    `movement` is the movement draw inside `draw`, if there is one, and `on_add` the other
    parts that learn from stored episodes (a termination rule still detecting, the count
    bonus, the reward check): storage adds reach them through `added`.
    """

    def __init__(
        self,
        *,
        goals: HindsightGoals,
        target: TargetPart,
        draw: Draw | None = None,
        stack: ObservationStack | None = None,
        prioritised: PrioritisedDraw | None = None,
        movement: MovementDraw | None = None,
        on_add: Sequence[LearnsFromAdds] = (),
    ) -> None:
        self.draw: Draw = draw or UniformDraw()
        self.goals = goals
        self.target = target
        self.stack = stack
        self.prioritised = prioritised
        self.on_add: tuple[LearnsFromAdds, ...] = tuple(
            part for part in (prioritised, movement, *on_add) if part is not None
        )
        """Everything that hears of storage adds, in this order."""

    def sample(
        self,
        storage: EpisodeStorage,
        batch_size: int,
        rng: np.random.Generator,
        episodes: np.ndarray | None = None,
    ) -> TransitionBatch:
        """A minibatch from all stored episodes by the run's draw, or uniform over the rows
        `episodes` if given (the normaliser's sample: always plain transitions)."""
        if storage.size == 0:
            raise ValueError("cannot sample from an empty storage")
        if episodes is None:
            drawn = self.draw(storage, batch_size, rng)
        else:
            drawn = draw_within(storage, episodes, batch_size, rng)
        episode, step = drawn.episode, drawn.step
        # Rows t and t+1 of each sampled transition in one gather: [B, 2, width].
        rows = storage.rows_at(episode[:, None], step[:, None] + _PAIR)
        cols = storage.columns
        goal, relabeled = self.goals(storage, episode, step, rows[:, 0, cols["desired_goal"]], rng)
        target = self.target(storage, episode, step, rows, goal, relabeled, rng)
        history = next_history = None
        if self.stack is not None:
            history, next_history = self.stack(storage, episode, step, target.next_steps)
        return TransitionBatch(
            observation=rows[:, 0, cols["observation"]],
            goal=goal,
            action=rows[:, 0, cols["action"]],
            reward=target.reward,
            next_observation=target.next_observation,
            discount=target.discount,
            terminated=target.terminated,
            relabeled=relabeled,
            weight=drawn.weight,
            transition=drawn.transition,
            history=history,
            next_history=next_history,
            sequence=drawn.sequence,
        )

    def added(self, storage: EpisodeStorage, rows: np.ndarray) -> list[str]:
        """Storage just wrote episodes into `rows` (the trainer calls this after each add):
        the messages of the parts whose decisions changed."""
        notes = [part.added(storage, rows) for part in self.on_add]
        return [note for note in notes if note]

    def update_priorities(self, batch: TransitionBatch, td_error: np.ndarray) -> None:
        """New priorities from the learner's per-sample TD errors on `batch`."""
        if self.prioritised is not None and batch.transition is not None:
            self.prioritised.update(batch.transition, td_error)

    def state_dict(self) -> dict[str, Any]:
        """The priorities (prioritised replay only; empty otherwise)."""
        return {} if self.prioritised is None else self.prioritised.state_dict()

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if self.prioritised is not None:
            self.prioritised.load_state_dict(state)

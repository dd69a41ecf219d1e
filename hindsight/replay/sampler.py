"""The HER sampler: uniform transitions, hindsight goals, rewards recomputed in batch.

Relabeling happens at sample time (as in baselines and SB3): a fraction `relabel_prob` =
k / (k + 1) of each minibatch swaps its goal for an achieved goal chosen by the strategy
(see `HerConfig.relabel_prob`). Sampling has no side effects on storage.

The options of `ReplayConfig` (issue 13) plug in at three places: which transitions are drawn
(prioritised, fresh), the return window after each one (n-step, floating, lambda; see
`replay.window`) and the reward's shape (one column per goal dimension). With all of them off
the one-step path below is the whole sampler.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from hindsight.config import ReplayConfig
from hindsight.replay import relabel, window
from hindsight.replay.movement import draw_by_movement, episode_movement
from hindsight.replay.priority import TransitionPriorities
from hindsight.replay.sequence import draw_sequences
from hindsight.replay.stack import add_history
from hindsight.replay.storage import EpisodeStorage
from hindsight.replay.terminated import BatchTerminated
from hindsight.replay.vector_reward import VectorRewardFn
from hindsight.types import TransitionBatch

_PAIR = np.arange(2)
RewardFn = Callable[[np.ndarray, np.ndarray, Any], Any]
TransitionRewardFn = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
"""(achieved goal of s_t, achieved goal of s_t+1, goal), each [B, goal_dim] -> rewards [B]."""
TerminationFn = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray]
"""(next achieved goal, goal, stored flag, relabeled, stored success) -> terminated [B]; see
`hindsight.envs.termination.TerminationRule`."""


class HerSampler:
    """Draws relabeled minibatches from an `EpisodeStorage`.

    `compute_reward` is the unwrapped env's own, called once per minibatch in this process.
    `compute_terminated`, when the env has one, decides termination for the chosen goal, so a
    relabeled transition never inherits a terminal flag that belonged to the original goal;
    a scalar answer is checked once (`replay.terminated`). A stored end that success does not
    explain (a crash) stays terminal under any goal.
    `transition_reward`, when given, replaces `compute_reward` for rewards that also need the
    achieved goal before the step (the paper's shaped rewards; see `replay.rewards`).
    Each sample's discount is `gamma`, or 0 where its goal is reached for good (terminated).
    `replay` adds issue 13's options; `vector_reward` gives per-dimension rewards [B, D].
    """

    def __init__(
        self,
        compute_reward: RewardFn,
        strategy: str,
        relabel_prob: float,
        compute_terminated: RewardFn | None = None,
        transition_reward: TransitionRewardFn | None = None,
        *,
        gamma: float,
        replay: ReplayConfig | None = None,
        vector_reward: VectorRewardFn | None = None,
        fresh_episodes: int = 1,
        termination: TerminationFn | None = None,
        actual_share: float = 0.0,
        stack: int = 1,
        sequence: tuple[int, int] | None = None,
        planned_updates: int = 0,
    ) -> None:
        """`stack` N > 1 adds each sample's N-1 previous observations (`replay.stack`).
        `sequence` (L, burn_in) draws minibatches as windows of L consecutive rows after
        burn_in warm-up steps (`replay.sequence`, for encoder.kind = gru); a sample of given
        `episodes` (the normaliser's) stays plain transitions. `planned_updates` is the run's
        length in updates, over which beta is annealed."""
        if not 0.0 <= relabel_prob <= 1.0:
            raise ValueError(f"relabel_prob must be in [0, 1], got {relabel_prob}")
        if not 0.0 < gamma <= 1.0:
            raise ValueError(f"gamma must be in (0, 1], got {gamma}")
        self.gamma = gamma
        self.stack = stack
        self.sequence = sequence
        self.compute_reward = compute_reward
        self.compute_terminated = (
            None if compute_terminated is None else BatchTerminated(compute_terminated)
        )
        self.transition_reward = transition_reward
        self.termination = termination
        """Decides instead of `compute_terminated` when given (the env's TerminationRule)."""
        self.strategy = strategy
        self.replay = replay or ReplayConfig()
        self.relabel_prob = (
            0.0 if strategy == "none" else min(relabel_prob, self.replay.her_max_ratio)
        )
        if sequence is not None and (
            self.replay.windowed
            or self.replay.prioritized
            or self.replay.fresh_frac > 0
            or self.replay.movement_share > 0
        ):
            raise ValueError(
                "sequence sampling (encoder.kind=gru) draws one-step transitions uniformly: "
                "turn off replay.n_step, replay.prioritized and replay.fresh_frac"
            )
        self.actual_share = actual_share
        """Share of relabeled goals drawn from stored desired goals (HerConfig.actual_share)."""
        self.vector_reward = vector_reward
        self.fresh_episodes = max(1, fresh_episodes)
        self.planned_updates = planned_updates
        self.priorities: TransitionPriorities | None = None
        """Built on the first `added` call, when the storage's size is known."""
        self._restored: dict[str, Any] | None = None
        """Checkpointed priorities waiting for the storage's size (`load_state_dict`)."""
        self.movement: np.ndarray | None = None
        """Per storage row, how far its achieved goal moved (replay.movement_share > 0); rebuilt
        from the storage itself, so a resumed run needs nothing from the checkpoint."""

    def added(self, storage: EpisodeStorage, rows: np.ndarray) -> None:
        """Storage just wrote episodes into `rows` (the trainer calls this after each add)."""
        r = self.replay
        if r.movement_share > 0:
            self._moved(storage, rows)
        if not r.prioritized:
            return
        if (
            self.priorities is None
            or self.priorities.tree.size != storage.capacity * storage.horizon
        ):
            self.priorities = TransitionPriorities(
                storage.capacity,
                storage.horizon,
                r.priority_alpha,
                r.priority_beta,
                r.priority_eps,
                beta_final=r.priority_beta_final,
                anneal_updates=self.planned_updates,
            )
            if self._restored is not None:  # the checkpoint's priorities, then the new rows
                self.priorities.load_state_dict(self._restored)
                self._restored = None
            else:  # a storage restored without priorities: its episodes start at priority 1
                rows = np.arange(storage.size)
        self.priorities.added(rows, storage.length[rows])

    def _moved(self, storage: EpisodeStorage, rows: np.ndarray) -> None:
        """Movement of the episodes just written to `rows` (all stored rows on first use)."""
        if self.movement is None or self.movement.shape[0] != storage.capacity:
            self.movement = np.zeros(storage.capacity, np.float64)
            rows = np.arange(storage.size)
        self.movement[rows] = episode_movement(
            storage.achieved_goal[rows], storage.length[rows], self.replay.movement_clip
        )

    def state_dict(self) -> dict[str, Any]:
        """The priorities (prioritised replay only; empty otherwise)."""
        if self.priorities is not None:
            return {"priorities": self.priorities.state_dict()}
        return {} if self._restored is None else {"priorities": self._restored}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Priorities are put back when the storage next adds episodes (its size is known
        then), so a resumed run draws from the same distribution it left."""
        self._restored = state.get("priorities")
        self.priorities = None

    def update_priorities(self, batch: TransitionBatch, td_error: np.ndarray) -> None:
        """New priorities from the learner's per-sample TD errors on `batch`."""
        if self.priorities is not None and batch.transition is not None:
            self.priorities.update(batch.transition, td_error)

    def sample(
        self,
        storage: EpisodeStorage,
        batch_size: int,
        rng: np.random.Generator,
        episodes: np.ndarray | None = None,
    ) -> TransitionBatch:
        """A minibatch from all stored episodes, or only from the rows `episodes` if given."""
        if storage.size == 0:
            raise ValueError("cannot sample from an empty storage")
        weight = transition = window = None
        if episodes is None and (
            self.replay.prioritized or self.replay.fresh_frac > 0 or self.replay.movement_share > 0
        ):
            ep, steps, drawn_weight = self._draw(storage, batch_size, rng)
            if self.replay.prioritized:
                weight, transition = drawn_weight, ep * storage.horizon + steps
        elif episodes is None and self.sequence is not None:
            length, burn_in = self.sequence
            ep, steps, window = draw_sequences(storage, batch_size, length, burn_in, rng)
            batch_size = ep.shape[0]
        else:
            lengths = (
                storage.length[: storage.size] if episodes is None else storage.length[episodes]
            )
            layout = storage.layout() if episodes is None else None
            local_ep, steps = relabel.sample_steps(lengths, batch_size, rng, layout)
            ep = local_ep if episodes is None else np.asarray(episodes)[local_ep]
        # Rows t and t+1 of each sampled transition in one gather: [B, 2, width]. `take` on
        # flat row numbers is about twice as fast as tuple fancy indexing here.
        flat_rows = storage.packed.reshape(-1, storage.packed.shape[-1])
        row = ep * (storage.horizon + 1) + steps
        pair = flat_rows.take(row[:, None] + _PAIR, axis=0)
        current, following = pair[:, 0], pair[:, 1]
        cols = storage.columns
        goal = current[:, cols["desired_goal"]]  # a copy: fancy indexing never aliases storage
        relabeled = relabel.relabel_mask(batch_size, self.relabel_prob, rng)
        if relabeled.any():
            idx = np.flatnonzero(relabeled)
            all_lengths = storage.length[: storage.size]
            goal_ep, goal_step = relabel.goal_indices(
                self.strategy,
                ep[idx],
                steps[idx],
                all_lengths,
                rng,
                storage.layout(),
            )
            # Whole rows, then the column: `take` on a strided view would copy the buffer.
            goal_rows = flat_rows.take(goal_ep * (storage.horizon + 1) + goal_step, axis=0)
            goal[idx] = goal_rows[:, cols["achieved_goal"]]
            if self.actual_share > 0.0:
                # mrl's "actual" goals: what other episodes were asked to reach.
                act = idx[rng.random(idx.shape[0]) < self.actual_share]
                act_ep, act_step = relabel.sample_steps(all_lengths, act.shape[0], rng)
                act_rows = flat_rows.take(act_ep * (storage.horizon + 1) + act_step, axis=0)
                goal[act] = act_rows[:, cols["desired_goal"]]
        if self.replay.windowed:
            batch = self._window(storage, flat_rows, ep, steps, goal, relabeled, rng)
            batch.weight, batch.transition = weight, transition
            return batch
        # The reward of (s_t, a_t, s_{t+1}) is earned on arrival: the achieved goal of s_{t+1}.
        next_achieved = following[:, cols["achieved_goal"]]
        achieved = current[:, cols["achieved_goal"]]
        reward = self._reward(achieved, next_achieved, goal).reshape(batch_size, -1)
        terminated = self._terminated(storage, ep, steps, next_achieved, goal, relabeled)
        batch = TransitionBatch(
            observation=current[:, cols["observation"]],
            goal=goal,
            action=current[:, cols["action"]],
            reward=reward if self.vector_reward is not None else reward.reshape(batch_size),
            next_observation=following[:, cols["observation"]],
            discount=np.where(terminated, 0.0, self.gamma).astype(np.float32),
            terminated=terminated,
            relabeled=relabeled,
            weight=weight,
            transition=transition,
        )
        batch.sequence = window
        return self._stacked(batch, storage, ep, steps, steps + 1)

    def _reward(self, achieved: np.ndarray, next_achieved: np.ndarray, goal: np.ndarray):
        """Rewards [N] (or [N, D] per dimension) of steps ag -> next_ag for `goal`, one call."""
        if self.vector_reward is not None:
            return np.asarray(self.vector_reward(next_achieved, goal, {}), np.float32)
        if self.transition_reward is not None:
            return np.asarray(self.transition_reward(achieved, next_achieved, goal), np.float32)
        return np.asarray(self.compute_reward(next_achieved, goal, {}), dtype=np.float32)

    def _draw(
        self, storage: EpisodeStorage, batch_size: int, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(episode rows, steps, importance weights) with prioritised and/or fresh draws; the
        fresh part is uniform over the newest episodes, with weight 1."""
        r = self.replay
        fresh = int(round(r.fresh_frac * batch_size))
        moved = int(round(r.movement_share * batch_size))
        rest = batch_size - fresh - moved
        if r.prioritized:
            if self.priorities is None:  # built from the checkpoint's, or all at priority 1
                self.added(storage, np.arange(0))
            assert self.priorities is not None
            ep, steps, weight = self.priorities.sample(rest, storage.num_transitions, rng)
        else:
            lengths = storage.length[: storage.size]
            ep, steps = relabel.sample_steps(lengths, rest, rng, storage.layout())
            weight = np.ones(rest, np.float32)
        if moved:
            if self.movement is None or self.movement.shape[0] != storage.capacity:
                self._moved(storage, np.arange(0))
            assert self.movement is not None
            size = storage.size
            move_ep, move_steps = draw_by_movement(
                self.movement[:size], storage.length[:size], moved, rng
            )
            ep = np.concatenate([ep, move_ep])
            steps = np.concatenate([steps, move_steps])
            weight = np.concatenate([weight, np.ones(moved, np.float32)])
        if fresh:
            count = min(self.fresh_episodes, storage.size)
            newest = (storage.next_index - 1 - np.arange(count)) % storage.capacity
            local, fresh_steps = relabel.sample_steps(storage.length[newest], fresh, rng)
            ep = np.concatenate([ep, newest[local]])
            steps = np.concatenate([steps, fresh_steps])
            weight = np.concatenate([weight, np.ones(fresh, np.float32)])
        return ep, steps, weight

    def _window(
        self,
        storage: EpisodeStorage,
        flat_rows: np.ndarray,
        ep: np.ndarray,
        steps: np.ndarray,
        goal: np.ndarray,
        relabeled: np.ndarray,
        rng: np.random.Generator,
    ) -> TransitionBatch:
        """The n-step (fixed, floating) or lambda sample of each (ep, step) for its goal: the
        window's states in one gather, its rewards and terminations in one batched call each."""
        r, n, cols = self.replay, self.replay.n_step, storage.columns
        B = ep.shape[0]
        lengths = storage.length[ep]
        states = window.state_indices(steps, lengths, n)  # [B, n+1]
        rows = flat_rows.take(ep[:, None] * (storage.horizon + 1) + states, axis=0)
        achieved = rows[:, :, cols["achieved_goal"]]
        goals = np.repeat(goal, n, axis=0)  # [B*n, G], row b*n + j
        before = achieved[:, :-1].reshape(B * n, -1)
        after = achieved[:, 1:].reshape(B * n, -1)
        reward = self._reward(before, after, goals).reshape(B, n, -1)
        if self.vector_reward is None:
            reward = reward[:, :, 0]
        done = self._window_done(storage, ep, states, after, goals, relabeled)
        valid = window.valid_steps(steps, lengths, done)
        if r.n_step_goals == "real":
            valid[relabeled, 1:] = False  # one-step targets for relabeled goals
        returns = window.k_step_returns(reward, valid, self.gamma)  # [B, n(, D)]
        done &= valid
        powers = (self.gamma ** np.arange(1, n + 1)).astype(np.float32)
        observation = rows[:, :, cols["observation"]]
        if r.n_step_mode == "lambda":
            w = window.lambda_weights(valid, r.td_lambda)  # [B, n]
            lam_reward = (returns * (w[..., None] if returns.ndim == 3 else w)).sum(axis=1)
            batch = TransitionBatch(
                observation=observation[:, 0],
                goal=goal,
                action=rows[:, 0, cols["action"]],
                reward=lam_reward.astype(np.float32),
                next_observation=observation[:, 1:],
                discount=(w * powers * ~done).astype(np.float32),
                terminated=np.asarray(done.any(axis=1)),
                relabeled=relabeled,
            )
            return self._stacked(batch, storage, ep, steps, states[:, 1:])
        k = window.draw_k(valid, n, r.n_step_mode == "floating", rng)
        b = np.arange(B)
        terminated = done[b, k - 1]
        batch = TransitionBatch(
            observation=observation[:, 0],
            goal=goal,
            action=rows[:, 0, cols["action"]],
            reward=returns[b, k - 1],
            next_observation=observation[b, k],
            discount=np.where(terminated, 0.0, powers[k - 1]).astype(np.float32),
            terminated=terminated,
            relabeled=relabeled,
        )
        return self._stacked(batch, storage, ep, steps, states[b, k])

    def _stacked(
        self,
        batch: TransitionBatch,
        storage: EpisodeStorage,
        ep: np.ndarray,
        steps: np.ndarray,
        next_steps: np.ndarray,
    ) -> TransitionBatch:
        """`batch` with the stacks of s_t and of the states it bootstraps from (`next_steps`,
        [B] or [B, K]) when the sampler stacks observations."""
        if self.stack > 1:
            add_history(batch, storage, ep, steps, next_steps, self.stack)
        return batch

    def _window_done(
        self,
        storage: EpisodeStorage,
        ep: np.ndarray,
        states: np.ndarray,
        after: np.ndarray,
        goals: np.ndarray,
        relabeled: np.ndarray,
    ) -> np.ndarray:
        """[B, n] termination of each window step for the sample's goal."""
        B, n = states.shape[0], states.shape[1] - 1
        step = np.minimum(states[:, :-1], storage.horizon - 1)
        stored = storage.terminated[ep[:, None], step].reshape(-1)
        success = storage.success[ep[:, None], step].reshape(-1) > 0.5
        done = self._done(after, goals, stored, np.repeat(relabeled, n), success)
        return done.reshape(B, n)

    def _terminated(
        self,
        storage: EpisodeStorage,
        ep: np.ndarray,
        steps: np.ndarray,
        next_achieved: np.ndarray,
        goal: np.ndarray,
        relabeled: np.ndarray,
    ) -> np.ndarray:
        stored = storage.terminated[ep, steps]
        success = storage.success[ep, steps] > 0.5
        return self._done(next_achieved, goal, stored, relabeled, success)

    def _done(
        self,
        next_achieved: np.ndarray,
        goal: np.ndarray,
        stored: np.ndarray,
        relabeled: np.ndarray,
        success: np.ndarray,
    ) -> np.ndarray:
        """[N] terminated for each row's goal: its goal ends the episode, or the env ended it
        for another reason than success under the real goal (a crash ends it for any goal)."""
        if self.termination is not None:
            done = self.termination(next_achieved, goal, stored, relabeled, success)
            return np.asarray(done, np.bool_).reshape(stored.shape)
        ended_otherwise = stored & ~success
        if self.compute_terminated is not None:
            reached = self.compute_terminated(next_achieved, goal, {}).reshape(stored.shape)
            return reached | ended_otherwise
        # Without a rule for the new goal: a real goal keeps its flag; a relabeled one ends
        # only where the env ended the episode for a reason other than success.
        return np.where(relabeled, ended_otherwise, stored)

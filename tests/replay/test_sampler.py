"""The sampler composes its three parts (draw, goal, target) and builds one frozen batch.

Tagged storage (tests.helpers): state s_t of episode e has observation (e, t) and achieved
goal (e, t, 0); stored goals (e, -1, 1) are never achieved.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hindsight.config import ReplayConfig
from hindsight.replay import EpisodeStorage, HerSampler
from hindsight.replay.draw import draw_for
from hindsight.replay.relabel import HindsightGoals, UniformDraw
from hindsight.replay.rewards import GoalReward
from hindsight.replay.stack import ObservationStack
from hindsight.replay.target import OneStepTarget, target_for
from tests.helpers import exact_match_reward, plain_her, tagged_storage

LENGTHS = [6, 3, 5]


def test_a_frozen_transition_batch_refuses_assignment():
    batch = plain_her(exact_match_reward).sample(
        tagged_storage(LENGTHS, 6), 32, np.random.default_rng(0)
    )
    with pytest.raises(dataclasses.FrozenInstanceError):
        batch.reward = np.zeros(32, np.float32)  # type: ignore[misc]
    changed = dataclasses.replace(batch, weight=np.ones(32, np.float32))
    assert batch.weight is None and changed.weight is not None


def test_the_batch_is_the_draw_then_the_goal_then_the_target_in_generator_order():
    storage = tagged_storage(LENGTHS, 6)
    goals = HindsightGoals("future", 0.8)
    target = OneStepTarget(GoalReward(exact_match_reward), 0.9)
    batch = HerSampler(goals=goals, target=target).sample(storage, 64, np.random.default_rng(5))

    rng = np.random.default_rng(5)  # the same three calls by hand, on the same generator
    drawn = UniformDraw()(storage, 64, rng)
    episode, step = drawn.episode, drawn.step
    stored_goal = storage.desired_goal[episode, step]
    goal, relabeled = goals(storage, episode, step, stored_goal, rng)
    rows = storage.packed[episode[:, None], step[:, None] + np.arange(2)]
    expected = target(storage, episode, step, rows, goal, relabeled, rng)

    np.testing.assert_array_equal(batch.observation, storage.observation[episode, step])
    np.testing.assert_array_equal(batch.action, storage.action[episode, step])
    np.testing.assert_array_equal(batch.goal, goal)
    np.testing.assert_array_equal(batch.relabeled, relabeled)
    for name in ("reward", "next_observation", "discount", "terminated"):
        np.testing.assert_array_equal(getattr(batch, name), getattr(expected, name))


def test_sampling_an_empty_storage_is_refused():
    with pytest.raises(ValueError, match="empty storage"):
        plain_her(exact_match_reward).sample(
            EpisodeStorage(2, 4, 2, 3, 1), 8, np.random.default_rng(0)
        )


def test_a_sample_of_given_episodes_is_uniform_over_them_whatever_the_draw():
    storage = tagged_storage(LENGTHS, 6)
    draw, prioritised, _ = draw_for(ReplayConfig(prioritized=True, fresh_frac=0.5))
    sampler = HerSampler(
        goals=HindsightGoals("future", 0.8),
        target=OneStepTarget(GoalReward(exact_match_reward), 0.9),
        draw=draw,
        prioritised=prioritised,
    )
    sampler.added(storage, np.arange(3))
    batch = sampler.sample(storage, 300, np.random.default_rng(1), episodes=np.array([1]))
    assert (batch.observation[:, 0] == 1).all()  # only the given row
    assert batch.weight is None and batch.transition is None  # no priorities to update


def test_stacks_follow_the_target_s_bootstrap_state():
    storage = tagged_storage(LENGTHS, 6)
    sampler = HerSampler(
        goals=HindsightGoals("future", 0.8),
        target=target_for(ReplayConfig(n_step=3), GoalReward(exact_match_reward), 0.9),
        stack=ObservationStack(2),
    )
    batch = sampler.sample(storage, 200, np.random.default_rng(2))
    # The frame before the bootstrap state s_t+k is s_t+k-1 of the same episode.
    before = batch.next_observation.copy()
    before[:, 1] -= 1
    assert batch.next_history is not None and batch.history is not None
    np.testing.assert_array_equal(batch.next_history[:, 0], before)
    np.testing.assert_array_equal(batch.history[:, 0, 0], batch.observation[:, 0])


def test_sampling_leaves_storage_and_the_stored_goals_unchanged():
    storage = tagged_storage(LENGTHS, 6)
    before = storage.packed.copy()
    plain_her(exact_match_reward, relabel_prob=1.0).sample(storage, 256, np.random.default_rng(0))
    np.testing.assert_array_equal(storage.packed, before)

"""Which goal a sample carries: its own, or a hindsight goal chosen by the strategy.

Tagged storage (tests.helpers): the achieved goal of s_t in episode e is (e, t, 0); the stored
goals are (e, -1, 1), so the third coordinate tells a stored goal from an achieved one.
"""

from __future__ import annotations

import numpy as np
import pytest

from hindsight.config import HerConfig
from hindsight.replay.relabel import HindsightGoals, UniformDraw
from tests.helpers import tagged_storage

LENGTHS = [6, 3, 5]


def choose(goals: HindsightGoals, n: int = 2000, seed: int = 0):
    storage = tagged_storage(LENGTHS, 6)
    rng = np.random.default_rng(seed)
    drawn = UniformDraw()(storage, n, rng)
    stored = storage.desired_goal[drawn.episode, drawn.step]
    goal, relabeled = goals(storage, drawn.episode, drawn.step, stored, rng)
    return drawn, stored, goal, relabeled


def test_relabel_prob_zero_keeps_every_stored_goal():
    _, stored, goal, relabeled = choose(HindsightGoals("future", 0.0))
    np.testing.assert_array_equal(goal, stored)
    assert not relabeled.any()


def test_strategy_none_relabels_nothing_whatever_the_probability():
    assert HindsightGoals("none", 0.8).relabel_prob == 0.0
    _, stored, goal, relabeled = choose(HindsightGoals("none", 0.8))
    np.testing.assert_array_equal(goal, stored)
    assert not relabeled.any()


def test_future_goals_are_achieved_later_in_the_same_episode():
    drawn, stored, goal, relabeled = choose(HindsightGoals("future", 0.8))
    assert 0.75 < relabeled.mean() < 0.85
    new = goal[relabeled]
    assert (new[:, 2] == 0).all()  # an achieved goal
    assert (new[:, 0] == drawn.episode[relabeled]).all()
    assert (new[:, 1] > drawn.step[relabeled]).all()
    np.testing.assert_array_equal(goal[~relabeled], stored[~relabeled])


def test_the_stored_goals_passed_in_are_left_unchanged():
    storage = tagged_storage(LENGTHS, 6)
    rng = np.random.default_rng(0)
    drawn = UniformDraw()(storage, 100, rng)
    stored = storage.desired_goal[drawn.episode, drawn.step]
    before = stored.copy()
    HindsightGoals("future", 1.0)(storage, drawn.episode, drawn.step, stored, rng)
    np.testing.assert_array_equal(stored, before)


def test_actual_goals_are_what_stored_episodes_were_asked_to_reach():
    _, _, goal, relabeled = choose(HindsightGoals("future", 1.0, actual_share=0.5))
    actual = goal[:, 2] == 1.0  # a stored desired goal, though relabeled
    assert relabeled.all() and 0.45 < actual.mean() < 0.55
    assert (goal[actual, 1] == -1).all()


def test_the_run_s_relabel_probability_is_her_s_capped_by_its_max_ratio():
    her = HerConfig(replay_k=4)
    assert HindsightGoals.from_config(her).relabel_prob == pytest.approx(0.8)
    capped = HindsightGoals.from_config(HerConfig(replay_k=her.replay_k, max_ratio=0.25))
    assert capped.relabel_prob == 0.25
    assert HindsightGoals.from_config(HerConfig(actual_share=0.5)).actual_share == 0.5


def test_a_relabel_probability_outside_zero_one_is_refused():
    with pytest.raises(ValueError, match=r"relabel_prob must be in \[0, 1\]"):
        HindsightGoals("future", 1.5)

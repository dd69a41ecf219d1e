"""Transitions are drawn uniformly over all stored transitions (the paper's buffer R), and
`random` goals uniformly over all stored states, whatever the episode lengths."""

from __future__ import annotations

import numpy as np

from hindsight.replay.relabel import goal_indices, sample_steps

DRAWS = 400_000


def test_a_length_one_episode_is_drawn_as_often_as_any_single_transition():
    lengths = np.array([1, 50, 50], np.int64)
    episodes, steps = sample_steps(lengths, DRAWS, np.random.default_rng(0))
    share = np.mean(episodes == 0)
    # Episode-first sampling gave it 1/3 of the draws; uniform gives 1/101.
    assert abs(share - 1 / 101) < 0.1 / 101 * 3
    assert (steps < lengths[episodes]).all() and (steps >= 0).all()


def test_every_stored_transition_has_the_same_chance():
    lengths = np.array([1, 3, 5, 2], np.int64)
    episodes, steps = sample_steps(lengths, DRAWS, np.random.default_rng(1))
    flat = np.concatenate([[0], np.cumsum(lengths)[:-1]])[episodes] + steps
    counts = np.bincount(flat, minlength=lengths.sum())
    expected = DRAWS / lengths.sum()
    assert np.abs(counts - expected).max() < 0.03 * expected


def test_random_goals_are_uniform_over_stored_states():
    lengths = np.array([1, 4, 2], np.int64)  # states 0..length: 2 + 5 + 3 = 10
    rows = np.zeros(DRAWS, np.int64)
    goal_ep, goal_step = goal_indices("random", rows, rows, lengths, np.random.default_rng(2))
    assert (goal_step <= lengths[goal_ep]).all()
    flat = np.concatenate([[0], np.cumsum(lengths + 1)[:-1]])[goal_ep] + goal_step
    counts = np.bincount(flat, minlength=10)
    assert np.abs(counts - DRAWS / 10).max() < 0.03 * DRAWS / 10

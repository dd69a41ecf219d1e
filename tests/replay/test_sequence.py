"""Sequence sampling for encoder.kind = gru: windows of consecutive steps of one episode,
burn-in before them, episode starts padded (hidden state zero) and padding rows masked."""

from __future__ import annotations

import numpy as np

from hindsight.replay import HerSampler
from hindsight.replay.draw import SequenceDraw
from hindsight.replay.relabel import HindsightGoals
from hindsight.replay.rewards import GoalReward
from hindsight.replay.sequence import sequence_starts, window_steps
from hindsight.replay.target import OneStepTarget
from tests.helpers import exact_match_reward, tagged_storage

HORIZON = 6
LENGTHS = [6, 2, 4]


def sequence_sampler(prob: float, length: int = 3, burn_in: int = 2) -> HerSampler:
    return HerSampler(
        goals=HindsightGoals("future", prob),
        target=OneStepTarget(GoalReward(exact_match_reward), 0.98),
        draw=SequenceDraw(length, burn_in),
    )


def draw(prob: float, length: int = 3, burn_in: int = 2, seed: int = 0):
    storage = tagged_storage(LENGTHS, HORIZON)  # observation[e, t] = (e, t)
    sampler = sequence_sampler(prob, length, burn_in)
    return sampler.sample(storage, 600, np.random.default_rng(seed))


def test_a_window_reaches_burn_in_steps_back_and_one_step_past_its_rows():
    assert window_steps(np.array([0, 4]), 2, 3).tolist() == [
        [-2, -1, 0, 1, 2, 3],  # 2 burn-in steps, 3 rows, the last row's next observation
        [2, 3, 4, 5, 6, 7],
    ]


def test_starts_cover_every_step_equally_first_and_last_included():
    lengths = np.array([6, 2, 4])
    ep, start = sequence_starts(lengths, 200_000, 3, np.random.default_rng(0))
    assert (start >= -2).all() and (start < lengths[ep]).all()
    rows = start[:, None] + np.arange(3)
    keep = (rows >= 0) & (rows < lengths[ep][:, None])
    flat = np.concatenate([[0], np.cumsum(lengths)])[np.repeat(ep, 3)] + rows.reshape(-1)
    counts = np.bincount(flat[keep.reshape(-1)], minlength=lengths.sum())
    np.testing.assert_allclose(counts / counts.mean(), 1.0, atol=0.05)


def test_windows_stay_in_one_episode_and_pad_its_start_and_end():
    batch = draw(0.8)
    w = batch.sequence
    S, W = w.started.shape
    assert (S, W) == (200, 2 + 3 + 1) and len(batch) == S * 3
    episode, step = w.observation[..., 0], w.observation[..., 1]
    # The sampler's first draw from the generator is the windows' starts.
    ep, start = sequence_starts(np.asarray(LENGTHS), S, 3, np.random.default_rng(0))
    assert (episode == ep[:, None]).all()  # never another episode's observations
    true_steps = window_steps(start, 2, 3)
    lengths = np.asarray(LENGTHS)[ep][:, None]
    np.testing.assert_array_equal(w.started, true_steps >= 0)
    np.testing.assert_array_equal(step, np.clip(true_steps, 0, lengths))  # nearest repeats
    rows = true_steps[:, 2:5]
    np.testing.assert_array_equal(w.valid, ((rows >= 0) & (rows < lengths)).reshape(-1))
    assert (~w.started).any() and (~w.valid).any()  # both padded cases are exercised


def test_each_row_is_its_window_s_step_and_the_next_observation_the_following_one():
    batch = draw(0.8)
    w, valid = batch.sequence, batch.sequence.valid
    now = w.observation[:, 2:5].reshape(-1, 2)
    after = w.observation[:, 3:6].reshape(-1, 2)
    np.testing.assert_array_equal(batch.observation[valid], now[valid])
    np.testing.assert_array_equal(batch.next_observation[valid], after[valid])


def test_relabeling_changes_the_goals_only_never_the_windows():
    plain, relabeled = draw(0.0), draw(1.0)  # same seed: the same windows
    for name in ("observation", "started", "valid"):
        np.testing.assert_array_equal(
            getattr(plain.sequence, name), getattr(relabeled.sequence, name)
        )
    assert not np.array_equal(plain.goal, relabeled.goal)


def test_the_normaliser_s_samples_of_given_episodes_stay_plain_transitions():
    storage = tagged_storage(LENGTHS, HORIZON)
    sampler = sequence_sampler(0.8)
    batch = sampler.sample(storage, 12, np.random.default_rng(0), episodes=np.array([0, 2]))
    assert batch.sequence is None and len(batch) == 12

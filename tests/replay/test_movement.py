"""Draws weighted by achieved-goal movement (replay.movement_share): episodes whose achieved
goal moved are replayed in proportion to how far it moved, clipped per step."""

from __future__ import annotations

import numpy as np
import pytest

from hindsight.config import ReplayConfig
from hindsight.config.checks import ConfigError
from hindsight.replay import HerSampler
from hindsight.replay.draw import draw_for
from hindsight.replay.movement import draw_by_movement, episode_movement
from hindsight.replay.relabel import HindsightGoals
from hindsight.replay.rewards import GoalReward
from hindsight.replay.target import OneStepTarget
from tests.helpers import exact_match_reward, tagged_storage


def test_movement_sums_clipped_steps_within_the_episode_length():
    ag = np.zeros((3, 5, 2))
    ag[1, 2:, 0] = 1.0  # one jump of 1.0, clipped to 0.5
    ag[2, 1:, 1] = np.arange(4) * 0.1  # 0.1 per step, but the episode is 2 steps long
    movement = episode_movement(ag, np.array([4, 4, 2]), clip=0.5)
    np.testing.assert_allclose(movement, [0.0, 0.5, 0.1])


def test_episodes_are_drawn_in_proportion_to_their_movement(rng):
    movement = np.array([0.0, 1.0, 3.0])
    ep, steps = draw_by_movement(movement, np.array([4, 4, 2]), 40_000, rng)
    counts = np.bincount(ep, minlength=3)
    assert counts[0] == 0
    assert counts[2] / counts[1] == pytest.approx(3.0, rel=0.05)
    assert (steps < np.array([4, 4, 2])[ep]).all() and (steps >= 0).all()


def test_nothing_moved_yet_draws_uniformly(rng):
    ep, _ = draw_by_movement(np.zeros(4), np.full(4, 3), 8_000, rng)
    assert np.bincount(ep, minlength=4).min() > 1_800


def test_the_movement_share_of_a_batch_comes_from_episodes_that_moved(rng):
    storage = tagged_storage([4, 4, 4], horizon=4)
    storage.achieved_goal[:2] = 0.0  # episodes 0 and 1 stand still; episode 2 moves each step
    draw, _, movement = draw_for(ReplayConfig(movement_share=0.75))
    sampler = HerSampler(
        goals=HindsightGoals("future", 0.0),
        target=OneStepTarget(GoalReward(exact_match_reward), 0.9),
        draw=draw,
        movement=movement,
    )
    sampler.added(storage, np.arange(3))
    episode = sampler.sample(storage, 4_000, rng).observation[:, 0]
    assert (episode[1000:] == 2).all()  # the movement part: only episode 2 moved
    share_of_two = (episode[:1000] == 2).mean()  # the uniform part
    assert 0.25 < share_of_two < 0.42


def test_rewritten_rows_get_their_new_movement(rng):
    storage = tagged_storage([4, 4], horizon=4)
    draw, _, movement = draw_for(ReplayConfig(movement_share=1.0, movement_clip=10.0))
    assert movement is not None
    movement.added(storage, np.arange(2))
    assert movement.movement is not None
    np.testing.assert_allclose(movement.movement, [4.0, 4.0])  # step t moves by 1 in t
    storage.achieved_goal[1] = 0.0
    movement.added(storage, np.array([1]))
    np.testing.assert_allclose(movement.movement, [4.0, 0.0])
    assert (draw(storage, 500, rng).episode == 0).all()


def test_movement_draws_cannot_be_combined_with_prioritised_replay():
    with pytest.raises(ConfigError, match="movement_share and replay.prioritized"):
        ReplayConfig(movement_share=0.5, prioritized=True)

"""mrl's futureactual mix: a share of relabeled goals are desired goals of stored episodes."""

from __future__ import annotations

import numpy as np
import pytest

from hindsight.config import HerConfig
from hindsight.config.checks import ConfigError
from hindsight.replay import HerSampler
from hindsight.replay.relabel import HindsightGoals
from hindsight.replay.rewards import GoalReward
from hindsight.replay.target import OneStepTarget
from tests.helpers import exact_match_reward, plain_her, tagged_storage

LENGTHS = [6, 3, 5, 6, 2, 6, 4, 6]


def sample(actual_share: float, seed: int = 0, n: int = 4000):
    storage = tagged_storage(LENGTHS, horizon=6)
    sampler = HerSampler(
        goals=HindsightGoals("future", 0.8, actual_share),
        target=OneStepTarget(GoalReward(exact_match_reward), 0.9),
    )
    return sampler.sample(storage, n, np.random.default_rng(seed))


def test_actual_goals_are_desired_goals_of_stored_episodes_in_the_given_share():
    batch = sample(actual_share=0.5)
    actual = batch.goal[:, 2] == 1.0  # tagged desired goals carry a 1 here, achieved ones 0
    real = ~batch.relabeled  # the transition's own desired goal
    assert (batch.goal[real, 0] == batch.observation[real, 0]).all() and actual[real].all()
    assert actual[batch.relabeled].mean() == pytest.approx(0.5, abs=0.03)
    # They come from every stored episode, not only the sampled transition's own.
    owners = batch.goal[batch.relabeled & actual, 0].astype(int)
    own = batch.observation[batch.relabeled & actual, 0].astype(int)
    assert set(owners) == set(range(len(LENGTHS))) and (owners != own).mean() > 0.5
    # The rest are the strategy's (future) achieved goals, rewarded as usual.
    future = batch.relabeled & ~actual
    assert (batch.goal[future, 1] >= batch.observation[future, 1] + 1).all()


def test_share_zero_draws_exactly_the_plain_her_batch():
    plain = plain_her(exact_match_reward, gamma=0.9).sample(
        tagged_storage(LENGTHS, 6), 512, np.random.default_rng(3)
    )
    mixed = sample(actual_share=0.0, seed=3, n=512)
    np.testing.assert_array_equal(plain.goal, mixed.goal)
    np.testing.assert_array_equal(plain.reward, mixed.reward)


def test_share_one_replaces_every_relabeled_goal_and_the_bound_is_checked():
    batch = sample(actual_share=1.0)
    assert (batch.goal[:, 2] == 1.0).all()
    with pytest.raises(ConfigError, match="actual_share"):
        HerConfig(actual_share=1.5)

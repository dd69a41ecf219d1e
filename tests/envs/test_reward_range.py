"""TD-target clips come from the rewards the learner sees, not from a -1/0 assumption."""

from __future__ import annotations

import pytest
import torch

from hindsight.algos.common import target_bounds, td_target
from hindsight.config import RewardConfig
from hindsight.replay.rewards import sample_reward_range


def test_minus_one_zero_rewards_keep_baselines_clip():
    assert target_bounds((-1.0, 0.0), 0.98) == pytest.approx((-50.0, 0.0))


def test_zero_one_rewards_clip_to_positive_returns_and_keep_a_success():
    bounds = target_bounds((0.0, 1.0), 0.9)
    assert bounds == pytest.approx((0.0, 10.0))
    # The hand computation: a success (r = 1, terminal) was clipped to 0 before.
    one = torch.ones(1)
    assert td_target(one, one, torch.zeros(1), 0.9, bounds).item() == 1.0
    assert td_target(one, one, torch.zeros(1), 0.9, (-10.0, 0.0)).item() == 0.0


def test_an_unknown_range_turns_clipping_off():
    assert target_bounds(None, 0.98) is None
    big = torch.full((1,), 1e6)
    assert td_target(big, torch.zeros(1), big, 0.5, None).item() == 1.5e6


def test_shaped_rewards_and_the_count_bonus_widen_the_range():
    shaped = RewardConfig(kind="shaped", shaped_lambda=1.0, shaped_p=2.0)
    assert sample_reward_range(shaped, (-1.0, 0.0), 2.0)[0] == (-4.0, 4.0)
    assert sample_reward_range(shaped, (-1.0, 0.0), None)[0] is None
    bonus = RewardConfig(count_bonus=0.5)
    assert sample_reward_range(bonus, (-1.0, 0.0), None)[0] == (-1.0, 0.5)
    assert sample_reward_range(RewardConfig(), (0.0, 1.0), None)[0] == (0.0, 1.0)

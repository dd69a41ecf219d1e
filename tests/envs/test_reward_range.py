"""TD-target clips come from the rewards the learner sees, not from a -1/0 assumption."""

from __future__ import annotations

import pytest
import torch

from hindsight.algos.factory import target_bounds as config_bounds
from hindsight.algos.losses import td_target
from hindsight.config import RewardConfig, TrainConfig, replace
from hindsight.replay.rewards import sample_reward_range
from hindsight.types import GoalEnvInfo
from tests.helpers import ANY_ACTION_BOUND


def target_bounds(reward_range, gamma, config=None):
    info = GoalEnvInfo(
        1, 1, 1, 10, ANY_ACTION_BOUND, ANY_ACTION_BOUND, None, reward_range=reward_range
    )
    return config_bounds(config or TrainConfig(algo="ddpg"), info, gamma)


def test_minus_one_zero_rewards_keep_baselines_clip():
    assert target_bounds((-1.0, 0.0), 0.98) == pytest.approx((-50.0, 0.0))


def test_zero_one_rewards_clip_to_positive_returns_and_keep_a_success():
    bounds = target_bounds((0.0, 1.0), 0.9)
    assert bounds == pytest.approx((0.0, 10.0))
    # By hand: a success (r = 1, terminal) bounded to [0, 10] keeps its reward of 1.
    one, terminal = torch.ones(1), torch.zeros(1)  # discount 0: the episode ended
    assert td_target(one, terminal, torch.zeros(1), bounds).item() == 1.0
    assert td_target(one, terminal, torch.zeros(1), (-10.0, 0.0)).item() == 0.0


def test_an_unknown_range_or_clip_target_false_turns_clipping_off():
    assert target_bounds(None, 0.98) is None
    assert (
        target_bounds(
            (-1.0, 0.0), 0.98, replace(TrainConfig(algo="ddpg"), {"learner.clip_target": False})
        )
        is None
    )
    big = torch.full((1,), 1e6)
    assert td_target(big, torch.full((1,), 0.5), big, None).item() == 1.5e6


def test_shaped_rewards_and_the_count_bonus_widen_the_range():
    shaped = RewardConfig(kind="shaped", shaped_lambda=1.0, shaped_p=2.0)
    assert sample_reward_range(shaped, (-1.0, 0.0), 2.0)[0] == (-4.0, 4.0)
    assert sample_reward_range(shaped, (-1.0, 0.0), None)[0] is None
    bonus = RewardConfig(count_bonus=0.5)
    assert sample_reward_range(bonus, (-1.0, 0.0), None)[0] == (-1.0, 0.5)
    assert sample_reward_range(RewardConfig(), (0.0, 1.0), None)[0] == (0.0, 1.0)

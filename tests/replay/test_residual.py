"""The reward check and reward.residual: what compute_reward leaves out of the env's reward."""

from __future__ import annotations

import numpy as np
import pytest

from hindsight.goal_functions import DETECT_STEPS, RewardGap
from hindsight.replay import EpisodeStorage, HerSampler
from hindsight.replay.relabel import HindsightGoals
from hindsight.replay.residual import StepResidual
from hindsight.replay.rewards import GoalReward
from hindsight.replay.target import NStepTarget, OneStepTarget, TargetPart
from hindsight.replay.window import ReturnWindow
from hindsight.types import EpisodeBatch

PENALTY = 10.0


def distance_reward(achieved, desired, info):
    """Minus the distance: the part of the step reward compute_reward knows."""
    return -np.linalg.norm(np.asarray(achieved) - desired, axis=-1)


def episodes(n: int = 4, horizon: int = 5, crash: bool = True, seed: int = 0) -> EpisodeBatch:
    """Random walks; with `crash`, even episodes end at step 3 with the penalty in the step
    reward (the last real step is terminal), odd ones run to the horizon."""
    rng = np.random.default_rng(seed)
    achieved = rng.normal(size=(n, horizon + 1, 2)).astype(np.float32)
    desired = np.repeat(rng.normal(size=(n, 1, 2)), horizon, axis=1).astype(np.float32)
    reward = distance_reward(achieved[:, 1:], desired, {}).astype(np.float32)
    length = np.full(n, horizon, np.int64)
    terminated = np.zeros((n, horizon), np.bool_)
    if crash:
        length[::2] = 3
        terminated[::2, 2] = True
        reward[::2, 2] -= PENALTY
        reward[::2, 3:] = 0.0
    return EpisodeBatch(
        observation=achieved.copy(),
        achieved_goal=achieved,
        desired_goal=desired,
        action=np.zeros((n, horizon, 1), np.float32),
        success=np.zeros((n, horizon), np.float32),
        terminated=terminated,
        length=length,
        reward=reward,
    )


def stored(batch: EpisodeBatch, capacity: int = 8) -> EpisodeStorage:
    storage = EpisodeStorage(capacity, batch.action.shape[1], 2, 2, 1)
    storage.add(batch)
    return storage


def sampler(residual: StepResidual | None, relabel_prob: float = 0.8, n_step: int = 1):
    reward = GoalReward(distance_reward)
    target: TargetPart = OneStepTarget(reward, 0.9, residual=residual)
    if n_step > 1:
        target = NStepTarget(ReturnWindow(reward, 0.9, n_step, residual=residual))
    learners = [residual] if residual is not None else []
    return HerSampler(goals=HindsightGoals("future", relabel_prob), target=target, on_add=learners)


def test_the_check_counts_the_steps_whose_env_reward_differs_and_which_were_terminal():
    gap = RewardGap()
    recomputed = np.array([-1.0, -2.0, -3.0, -4.0], np.float32)
    stored_rewards = recomputed + np.array([0.0, 1e-7, -10.0, -12.0], np.float32)
    gap.add(stored_rewards, recomputed, np.array([False, False, True, False]))
    assert (gap.steps, gap.differ, gap.terminal, gap.differ_terminal) == (4, 2, 1, 1)
    assert (gap.low, gap.high, gap.total) == (-12.0, -10.0, -22.0)
    line = gap.describe("collected steps")
    assert "differs from compute_reward under the real goal on 2 of 4 collected steps" in line
    assert "by -12 to -10 (mean -11); 1 of them terminal, of 1 terminal steps" in line


def test_the_check_leaves_non_finite_rewards_to_the_guards():
    gap = RewardGap()
    gap.add(np.array([np.nan, -1.0]), np.array([-1.0, np.nan]), np.zeros(2, np.bool_))
    assert gap.steps == 0 and "not checked" in gap.describe("random steps")


def test_collected_episodes_feed_the_check_and_its_epoch_note_comes_once():
    residual = StepResidual("none", distance_reward)
    storage = stored(episodes())
    residual.added(storage, np.arange(4))
    # 2 crashed episodes of 3 steps, 2 of 5: 16 real steps, the 2 crashes differ.
    assert (residual.gap.steps, residual.gap.differ, residual.gap.differ_terminal) == (16, 2, 2)
    note = residual.epoch_note()
    assert (
        note is not None and "2 of 16 collected steps" in note and "reward.residual detect" in note
    )
    assert residual.epoch_note() is None


def test_agreeing_rewards_give_no_note():
    residual = StepResidual("detect", distance_reward)
    residual.added(stored(episodes(crash=False)), np.arange(4))
    assert residual.gap.differ == 0 and residual.epoch_note() is None
    assert residual.active == "none"


def test_detect_puts_the_difference_back_once_enough_steps_differ():
    residual = StepResidual("detect", distance_reward)
    residual.added(stored(episodes(n=2)), np.arange(2))  # one crash: below DETECT_STEPS
    assert residual.active == "none"
    residual.added(stored(episodes(n=2 * DETECT_STEPS)), np.arange(2 * DETECT_STEPS))
    assert residual.active == "all"
    note = residual.epoch_note()
    assert note is not None and "get the difference added (reward.residual detect)" in note


def test_a_difference_seen_at_start_up_is_kept_from_the_first_sample():
    assert StepResidual("detect", distance_reward, detected=True).active == "all"


def test_none_recomputes_every_reward(rng):
    storage = stored(episodes())
    batch = sampler(StepResidual("none", distance_reward)).sample(storage, 400, rng)
    next_achieved = batch.next_observation  # observation == achieved goal here
    np.testing.assert_allclose(batch.reward, distance_reward(next_achieved, batch.goal, {}))


def test_real_keeps_the_stored_reward_of_samples_that_keep_their_goal(rng):
    storage = stored(episodes())
    batch = sampler(StepResidual("real", distance_reward)).sample(storage, 400, rng)
    recomputed = distance_reward(batch.next_observation, batch.goal, {})
    real, moved = ~batch.relabeled, batch.relabeled
    crashed = batch.terminated
    assert (real & crashed).any() and (moved & crashed).any()
    np.testing.assert_allclose(batch.reward[real], (recomputed - PENALTY * crashed)[real], 1e-5)
    np.testing.assert_allclose(batch.reward[moved], recomputed[moved], 1e-5)


def test_all_adds_the_difference_to_relabeled_samples_too(rng):
    storage = stored(episodes())
    batch = sampler(StepResidual("all", distance_reward)).sample(storage, 400, rng)
    recomputed = distance_reward(batch.next_observation, batch.goal, {})
    assert (batch.relabeled & batch.terminated).any()
    np.testing.assert_allclose(batch.reward, recomputed - PENALTY * batch.terminated, 1e-5)


def test_n_step_windows_carry_the_difference_of_each_step(rng):
    storage = stored(episodes(horizon=6))
    plain = sampler(StepResidual("none", distance_reward), n_step=3)
    kept = sampler(StepResidual("all", distance_reward), n_step=3)
    a = plain.sample(storage, 400, np.random.default_rng(5))
    b = kept.sample(storage, 400, np.random.default_rng(5))
    np.testing.assert_array_equal(a.goal, b.goal)
    # A window reaches the crash (discount 0 there) and only then carries the penalty.
    difference = a.reward - b.reward
    assert set(np.round(difference[~b.terminated], 4)) == {0.0}
    assert (np.abs(difference[b.terminated]) >= PENALTY * 0.9**2 - 1e-4).all()


def test_rewards_not_recorded_keep_the_recomputed_reward(rng):
    batch = episodes()
    batch.reward = None  # a batch, or a checkpoint, from before step rewards were kept
    storage = stored(batch)
    assert np.isnan(storage.reward[:4]).all()
    out = sampler(StepResidual("all", distance_reward)).sample(storage, 200, rng)
    np.testing.assert_allclose(out.reward, distance_reward(out.next_observation, out.goal, {}))


@pytest.mark.parametrize("mode", ["none", "detect", "all"])
def test_batches_of_an_env_whose_rewards_agree_are_unchanged_bit_for_bit(mode):
    storage = stored(episodes(crash=False))
    # Sparse rewards, as Fetch's and bit flipping's: keeping them changes no bit.
    sparse = lambda a, d, info: -(np.linalg.norm(a - d, axis=-1) > 0.5).astype(np.float32)  # noqa: E731
    storage.reward[:4] = sparse(storage.achieved_goal[:4, 1:], storage.desired_goal[:4], {})
    plain = HerSampler(
        goals=HindsightGoals("future", 0.8), target=OneStepTarget(GoalReward(sparse), 0.9)
    )
    residual = StepResidual(mode, sparse)
    residual.added(storage, np.arange(4))
    checked = HerSampler(
        goals=HindsightGoals("future", 0.8),
        target=OneStepTarget(GoalReward(sparse), 0.9, residual=residual),
    )
    a = plain.sample(storage, 300, np.random.default_rng(3))
    b = checked.sample(storage, 300, np.random.default_rng(3))
    for name in ("observation", "goal", "action", "reward", "next_observation", "discount"):
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes(), name


def test_state_round_trips():
    residual = StepResidual("detect", distance_reward)
    residual.added(stored(episodes(n=8)), np.arange(8))
    residual.epoch_note()
    again = StepResidual("detect", distance_reward)
    again.load_state_dict(residual.state_dict())
    assert again.gap == residual.gap and again.detected and again.reported

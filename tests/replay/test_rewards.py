"""Reward overrides at sample time (shaped rewards, count bonus) and the single-goal setting."""

from __future__ import annotations

from typing import Any, cast

import numpy as np
import pytest

from hindsight.cli import build_parser, config_from_args
from hindsight.config import RewardConfig, TrainConfig
from hindsight.config.checks import ConfigError
from hindsight.envs import EnvSpecError, make_vector_env
from hindsight.envs.single_goal import SingleGoal
from hindsight.replay import EpisodeStorage, HerSampler
from hindsight.replay.relabel import HindsightGoals
from hindsight.replay.rewards import (
    CountBonus,
    GoalReward,
    SampleReward,
    TransitionReward,
    VectorReward,
    build_sample_reward,
    shaped_reward,
    step_reward,
    trained_reward_range,
)
from hindsight.replay.target import OneStepTarget
from hindsight.replay.vector_reward import per_dimension_reward
from hindsight.types import EpisodeBatch, GoalEnvInfo
from tests.helpers import ANY_ACTION_BOUND, exact_match_reward, tagged_storage
from tests.toy_envs import PointGoalEnv


def test_shaped_reward_is_the_papers_formula():
    g = np.array([[0.0, 0.0], [0.0, 0.0]])
    before = np.array([[3.0, 4.0], [1.0, 0.0]])  # distances 5 and 1
    after = np.array([[0.0, 2.0], [0.0, 3.0]])  # distances 2 and 3
    np.testing.assert_allclose(shaped_reward(before, after, g, 0.0, 2.0), [-4.0, -9.0])
    np.testing.assert_allclose(shaped_reward(before, after, g, 1.0, 1.0), [3.0, -2.0])


def test_sampler_gives_relabeled_transitions_the_shaped_reward_of_their_new_goal(rng):
    storage = tagged_storage([6, 4, 6], horizon=6)
    seen: dict[str, np.ndarray] = {}

    def spy(achieved, next_achieved, goal):
        seen.update(achieved=achieved.copy(), next_achieved=next_achieved.copy())
        return shaped_reward(achieved, next_achieved, goal, 1.0, 2.0)

    sampler = HerSampler(
        goals=HindsightGoals("future", 0.8),
        target=OneStepTarget(TransitionReward(spy), 0.98),
    )
    batch = sampler.sample(storage, 500, rng)
    assert batch.relabeled.any() and not batch.relabeled.all()
    # The reward sees the achieved goals of s_t and s_t+1 of the very transition sampled
    # (tagged storage: achieved goal = (episode, step, 0), observation = (episode, step)).
    np.testing.assert_array_equal(seen["achieved"][:, :2], batch.observation)
    np.testing.assert_array_equal(seen["next_achieved"][:, :2], batch.next_observation)
    expected = shaped_reward(seen["achieved"], seen["next_achieved"], batch.goal, 1.0, 2.0)
    np.testing.assert_allclose(batch.reward, expected)


def episodes_at(points: np.ndarray, length: np.ndarray) -> EpisodeBatch:
    """Episodes whose achieved goals are `points` [E, T+1, 3]."""
    E, T1, _ = points.shape
    T = T1 - 1
    return EpisodeBatch(
        observation=np.zeros((E, T1, 1), np.float32),
        achieved_goal=points.astype(np.float32),
        desired_goal=np.zeros((E, T, 3), np.float32),
        action=np.zeros((E, T, 1), np.float32),
        success=np.zeros((E, T), np.float32),
        terminated=np.zeros((E, T), np.bool_),
        length=length,
    )


def test_count_bonus_counts_reached_states_per_cell_and_decays_as_one_over_sqrt_n():
    bonus = CountBonus(beta=0.5, cell=0.1)
    points = np.zeros((2, 5, 3))
    points[0, 1:] = [0.01, 0.02, 0.03]  # s_1..s_4 of episode 0 in one cell
    points[1, :] = [0.55, 0.55, 0.55]  # episode 1 ends after 1 step: s_1 is real, s_2.. padding
    bonus.observe(points.astype(np.float32), np.array([4, 1]))
    here = np.array([[0.05, 0.05, 0.05], [0.51, 0.59, 0.52], [0.95, 0.95, 0.95]])
    # 4 visits, 1 visit, never visited (counts as 1); s_0 and padding are not visits.
    np.testing.assert_allclose(bonus(here), [0.25, 0.5, 0.5])
    assert bonus.counts.sum() == 5
    restored = CountBonus(beta=0.5, cell=0.1)
    restored.load_state_dict(bonus.state_dict())  # what a resumed run keeps
    np.testing.assert_array_equal(restored(here), bonus(here))


def test_sample_reward_adds_the_bonus_to_the_env_reward_and_default_is_untouched():
    assert build_sample_reward(RewardConfig(), exact_match_reward) is None
    reward = SampleReward(RewardConfig(count_bonus=1.0, count_cell=1.0), exact_match_reward)
    storage = EpisodeStorage(capacity=2, horizon=4, obs_dim=1, goal_dim=3, action_dim=1)
    rows = storage.add(episodes_at(np.zeros((1, 5, 3)), np.array([4])))
    reward.added(storage, rows)  # the sampler passes each add on
    goal = np.zeros((2, 3))
    got = reward(np.zeros((2, 3)), np.array([[0.5, 0.5, 0.5], [5.0, 5.0, 5.0]]), goal)
    np.testing.assert_allclose(got, [-1.0 + 0.5, -1.0 + 1.0])
    with pytest.raises(ConfigError, match="unknown reward.kind 'dense': choose one of env, shaped"):
        TrainConfig(reward=RewardConfig(kind=cast(Any, "dense")))


def test_the_sample_s_reward_is_the_vector_then_the_replacement_then_the_env_s():
    def shaped(a, n, g):
        return shaped_reward(a, n, g, 1.0, 2.0)

    vector = per_dimension_reward(0.1)
    assert step_reward(exact_match_reward) == GoalReward(exact_match_reward)
    assert step_reward(exact_match_reward, shaped) == TransitionReward(shaped)
    assert step_reward(exact_match_reward, None, vector) == VectorReward(vector)
    before, after = np.zeros((2, 3)), np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    goal = np.zeros((2, 3))
    env = GoalReward(exact_match_reward)(before, after, goal)  # reads the state after
    assert env.dtype == np.float32 and env.tolist() == [0.0, -1.0]
    per_dim = VectorReward(vector)(before, after, goal)
    assert VectorReward.per_dimension and per_dim.tolist() == [[0, 0, 0], [-1, 0, 0]]


def test_the_trained_reward_range_is_the_env_s_unless_replay_replaces_the_reward():
    bounds = ANY_ACTION_BOUND  # action_low and action_high, never read here
    info = GoalEnvInfo(1, 3, 1, 10, bounds, bounds, None, (-1.0, 0.0), "probed", goal_diameter=2.0)
    assert trained_reward_range(RewardConfig(), info) is info
    shaped = trained_reward_range(RewardConfig(kind="shaped", shaped_lambda=1.0), info)
    assert shaped.reward_range == (-4.0, 4.0) and "shaped reward" in shaped.reward_note
    bonus = trained_reward_range(RewardConfig(count_bonus=0.5), info)
    assert bonus.reward_range == (-1.0, 0.5) and "count bonus" in bonus.reward_note


def test_single_goal_fixes_the_goal_the_env_rewards_and_reports():
    env = SingleGoal(PointGoalEnv())
    goals = []
    for seed in range(4):
        obs, _ = env.reset(seed=seed)
        goals.append(obs["desired_goal"])
        np.testing.assert_array_equal(cast(PointGoalEnv, env.unwrapped).goal, obs["desired_goal"])
    assert all(np.array_equal(goals[0], g) for g in goals)
    plain = PointGoalEnv()
    plain.reset(seed=0)
    np.testing.assert_array_equal(goals[0], plain.goal)  # the env's own goal for seed 0
    assert not np.array_equal(plain.reset(seed=1)[0]["desired_goal"], goals[0])


class GoallessEnv(PointGoalEnv):
    """Keeps its goal under another name, so a wrapper cannot fix it."""

    def reset(self, *, seed=None, options=None):
        obs, info = super().reset(seed=seed)
        self.target = self.__dict__.pop("goal")
        return obs, info


def test_single_goal_on_an_env_without_unwrapped_goal_names_the_fix():
    with pytest.raises(EnvSpecError, match="unwrapped.goal"):
        SingleGoal(GoallessEnv())


def test_cli_flags_for_single_goal_and_reward_override():
    args = build_parser().parse_args(
        [
            "train",
            "--single-goal",
            "--reward",
            "shaped",
            "--set",
            "reward.shaped_lambda=1",
            "--set",
            "reward.shaped_p=1",
        ]
    )
    config = config_from_args(args)
    assert config.single_goal and config.reward.kind == "shaped"
    assert (config.reward.shaped_lambda, config.reward.shaped_p) == (1.0, 1.0)
    assert not config_from_args(build_parser().parse_args(["train"])).single_goal


def test_vector_env_single_goal_on_fetch_push():
    envs = make_vector_env("FetchPush-v4", 2, single_goal=True)
    obs, _ = envs.reset(seed=3)
    assert np.array_equal(obs["desired_goal"][0], obs["desired_goal"][1])
    obs2, _, _, _, _ = envs.step(envs.action_space.sample())
    np.testing.assert_array_equal(obs2["desired_goal"], obs["desired_goal"])
    assert not np.array_equal(obs["achieved_goal"][0], obs["achieved_goal"][1])

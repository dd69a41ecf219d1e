"""The relabel strategies of paper section 4.5, as properties over random episode layouts."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hindsight.config import HerConfig
from tests.helpers import exact_match_reward, plain_her, tagged_storage

HORIZON = 6
layouts = st.lists(st.integers(1, HORIZON), min_size=1, max_size=8)
seeds = st.integers(0, 2**31 - 1)


def draw(strategy: str, lengths: list[int], seed: int, prob: float = 1.0, n: int = 256):
    storage = tagged_storage(lengths, HORIZON)
    sampler = plain_her(exact_match_reward, strategy, prob)
    batch = sampler.sample(storage, n, np.random.default_rng(seed))
    episode = batch.observation[:, 0].astype(int)  # the tag: which episode row
    step = batch.observation[:, 1].astype(int)
    return storage, batch, episode, step


@settings(max_examples=40, deadline=None)
@given(layouts, seeds)
def test_future_goals_come_from_later_states_of_the_same_episode(lengths, seed):
    _, batch, episode, step = draw("future", lengths, seed)
    goal_episode, goal_step = batch.goal[:, 0].astype(int), batch.goal[:, 1].astype(int)
    assert (goal_episode == episode).all()
    assert (goal_step >= step + 1).all()
    assert (goal_step <= np.asarray(lengths)[episode]).all()


@settings(max_examples=40, deadline=None)
@given(layouts, seeds)
def test_final_is_the_achieved_goal_after_the_last_action(lengths, seed):
    _, batch, episode, _ = draw("final", lengths, seed)
    assert (batch.goal[:, 0] == episode).all()
    assert (batch.goal[:, 1] == np.asarray(lengths)[episode]).all()


@settings(max_examples=40, deadline=None)
@given(layouts, seeds)
def test_episode_goals_come_from_states_of_the_same_episode(lengths, seed):
    _, batch, episode, _ = draw("episode", lengths, seed)
    assert (batch.goal[:, 0] == episode).all()
    goal_step = batch.goal[:, 1]
    assert ((goal_step >= 0) & (goal_step <= np.asarray(lengths)[episode])).all()


@settings(max_examples=40, deadline=None)
@given(layouts, seeds)
def test_random_goals_come_from_states_that_exist_in_storage(lengths, seed):
    _, batch, _, _ = draw("random", lengths, seed)
    goal_episode, goal_step = batch.goal[:, 0].astype(int), batch.goal[:, 1]
    assert ((goal_episode >= 0) & (goal_episode < len(lengths))).all()
    assert ((goal_step >= 0) & (goal_step <= np.asarray(lengths)[goal_episode])).all()


def test_random_goals_reach_other_episodes():
    _, batch, episode, _ = draw("random", [HORIZON] * 8, seed=1)
    assert (batch.goal[:, 0] != episode).mean() > 0.5


@settings(max_examples=40, deadline=None)
@given(layouts, seeds, st.sampled_from(["future", "final", "episode", "random", "none"]))
def test_transitions_never_come_from_padding(lengths, seed, strategy):
    _, _, episode, step = draw(strategy, lengths, seed)
    assert (step < np.asarray(lengths)[episode]).all()


@settings(max_examples=30, deadline=None)
@given(layouts, seeds, st.sampled_from(["future", "final", "episode", "random"]))
def test_relabel_prob_zero_leaves_goals_and_rewards_untouched(lengths, seed, strategy):
    storage, batch, episode, step = draw(strategy, lengths, seed, prob=0.0)
    np.testing.assert_array_equal(batch.goal, storage.desired_goal[episode, step])
    assert not batch.relabeled.any()
    assert (batch.reward == -1.0).all()  # the tagged desired goals are never achieved


@pytest.mark.parametrize("k", [1, 4, 8])
def test_fraction_relabeled_matches_k_over_k_plus_one(k):
    prob = HerConfig(replay_k=k).relabel_prob
    assert prob == pytest.approx(k / (k + 1))
    n = 20_000
    _, batch, _, _ = draw("future", [HORIZON] * 4, seed=k, prob=prob, n=n)
    sigma = np.sqrt(prob * (1 - prob) / n)
    assert abs(batch.relabeled.mean() - prob) < 5 * sigma
    relabeled_goal = batch.goal[:, 2] == 0.0  # tagged achieved goals have a 0 third coordinate
    np.testing.assert_array_equal(relabeled_goal, batch.relabeled)


def test_strategy_none_never_relabels():
    assert HerConfig(strategy="none", replay_k=4).relabel_prob == 0.0
    _, batch, _, _ = draw("none", [HORIZON] * 3, seed=0, prob=0.8)
    assert not batch.relabeled.any()


@settings(max_examples=30, deadline=None)
@given(layouts, seeds, st.sampled_from(["future", "final", "episode", "random"]))
def test_rewards_are_recomputed_from_the_next_achieved_goal(lengths, seed, strategy):
    storage, batch, episode, step = draw(strategy, lengths, seed, prob=0.5)
    next_achieved = storage.achieved_goal[episode, step + 1]
    np.testing.assert_array_equal(batch.reward, exact_match_reward(next_achieved, batch.goal, {}))
    np.testing.assert_array_equal(batch.next_observation, storage.observation[episode, step + 1])


def test_future_with_k_relabels_reach_the_goal_sometimes():
    # future goals equal the next achieved goal when t' = t + 1: those rewards must be 0.
    _, batch, _, step = draw("future", [HORIZON] * 4, seed=3, prob=1.0, n=4000)
    hit = batch.goal[:, 1] == step + 1
    assert hit.any()
    assert (batch.reward[hit] == 0.0).all() and (batch.reward[~hit] == -1.0).all()


def test_sampling_has_no_side_effects_on_storage():
    storage = tagged_storage([HORIZON, 3, 5], HORIZON)
    before = {k: np.copy(v) for k, v in storage.state_dict().items()}
    plain_her(exact_match_reward).sample(storage, 512, np.random.default_rng(0))
    for key, value in storage.state_dict().items():
        np.testing.assert_array_equal(value, before[key])


def test_rewards_equal_fetch_compute_reward_on_the_chosen_goals():
    from hindsight.envs import make_env

    env: Any = make_env("FetchReach-v4").unwrapped  # gymnasium-robotics' untyped FetchReachEnv
    rng = np.random.default_rng(0)
    storage = tagged_storage([HORIZON] * 4, HORIZON)
    # Achieved goals close enough that some relabeled goals fall within Fetch's 5 cm threshold.
    storage.achieved_goal[:] = rng.normal(0, 0.05, storage.achieved_goal.shape)
    batch = plain_her(env.compute_reward).sample(storage, 1000, rng)
    episode, step = batch.observation[:, 0].astype(int), batch.observation[:, 1].astype(int)
    expected = env.compute_reward(storage.achieved_goal[episode, step + 1], batch.goal, {})
    np.testing.assert_array_equal(batch.reward, expected)
    assert (batch.reward == 0.0).any() and (batch.reward == -1.0).any()

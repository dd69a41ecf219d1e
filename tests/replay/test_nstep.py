"""n-step, floating and lambda windows against hand computations.

Tagged storage (tests.helpers): state s_t of episode e has observation (e, t) and achieved
goal (e, t, 0); real goals (e, -1, 1) are never achieved, so every real-goal reward is -1.
With gamma = 0.5 and n = 3 the numbers below are small enough to check by hand.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from hindsight.algos.losses import td_target
from hindsight.config import HerConfig, ReplayConfig
from hindsight.config.checks import ConfigError
from hindsight.replay import HerSampler
from hindsight.replay.relabel import HindsightGoals
from hindsight.replay.rewards import GoalReward
from hindsight.replay.target import target_for
from hindsight.replay.termination import TerminationRule, terminated_by
from tests.helpers import exact_match_reward, tagged_storage

GAMMA = 0.5


def reached(achieved: np.ndarray, goal: np.ndarray, info: object) -> np.ndarray:
    return np.linalg.norm(achieved - goal, axis=-1) < 1e-6


def sample(replay: ReplayConfig, prob: float, n: int = 4000, terminated_rule=reached, seed=0):
    storage = tagged_storage([5, 3], horizon=6)
    storage.terminated[1, 2] = True  # episode 1 ends at its real goal after step 2 ...
    storage.success[1, 2] = 1.0  # ... on success, so only its own goal ends there
    termination = TerminationRule() if terminated_rule is None else terminated_by(terminated_rule)
    sampler = HerSampler(
        goals=HindsightGoals("future", prob),
        target=target_for(replay, GoalReward(exact_match_reward), GAMMA, termination),
    )
    batch = sampler.sample(storage, n, np.random.default_rng(seed))
    return storage, batch, batch.observation[:, 0].astype(int), batch.observation[:, 1].astype(int)


def rows(batch, episode, step, e, t, goal_step=None):
    """Samples of transition (e, t) with the real goal (goal_step None) or relabeled to the
    achieved goal of state goal_step."""
    if goal_step is None:
        keep = ~batch.relabeled
    else:
        keep = batch.relabeled & (batch.goal[:, 1] == goal_step)
    mask = keep & (episode == e) & (step == t)
    assert mask.any(), "the tagged layout always draws this transition"
    return mask


def test_fixed_n_step_sums_three_real_goal_rewards_and_bootstraps_three_steps_ahead():
    _, batch, episode, step = sample(ReplayConfig(n_step=3), prob=0.0)
    m = rows(batch, episode, step, 0, 0)
    assert np.allclose(batch.reward[m], -1 - 0.5 - 0.25)
    assert np.allclose(batch.discount[m], 0.125)
    assert (batch.next_observation[m] == [0, 3]).all()


def test_window_past_the_episode_end_stops_there_and_still_bootstraps():
    _, batch, episode, step = sample(ReplayConfig(n_step=3), prob=0.0)
    m = rows(batch, episode, step, 0, 3)  # steps 3 and 4 remain of an episode of length 5
    assert np.allclose(batch.reward[m], -1.5)
    assert np.allclose(batch.discount[m], 0.25)
    assert (batch.next_observation[m] == [0, 5]).all()
    assert not batch.terminated[m].any()


def test_relabeled_goal_reached_inside_the_window_terminates_it():
    _, batch, episode, step = sample(ReplayConfig(n_step=3), prob=1.0)
    m = rows(batch, episode, step, 0, 0, goal_step=2)  # goal = achieved goal of s_2
    assert np.allclose(batch.reward[m], -1.0 + 0.5 * 0.0)  # r_0 = -1, r_1 = 0, then it ends
    assert np.allclose(batch.discount[m], 0.0)
    assert batch.terminated[m].all()


def test_stored_termination_of_a_real_goal_ends_the_window_without_a_termination_rule():
    _, batch, episode, step = sample(ReplayConfig(n_step=3), prob=0.0, terminated_rule=None)
    m = rows(batch, episode, step, 1, 1)  # steps 1, 2 of episode 1; step 2 terminated
    assert np.allclose(batch.reward[m], -1.5)
    assert np.allclose(batch.discount[m], 0.0)
    assert batch.terminated[m].all()


def test_floating_k_is_redrawn_per_sample_in_one_to_n():
    _, batch, episode, step = sample(ReplayConfig(n_step=3, n_step_mode="floating"), 0.0)
    m = rows(batch, episode, step, 0, 0)
    k = np.rint(np.log(batch.discount[m]) / np.log(GAMMA)).astype(int)
    assert set(k) == {1, 2, 3}
    returns = {1: -1.0, 2: -1.5, 3: -1.75}
    assert np.allclose(batch.reward[m], [returns[i] for i in k])
    assert (batch.next_observation[m][:, 1] == k).all()
    counts = np.bincount(k, minlength=4)[1:]
    assert counts.min() > 0.2 * counts.sum()  # about a third each


def test_goals_real_gives_relabeled_samples_one_step_targets():
    replay = ReplayConfig(n_step=3, n_step_goals="real")
    _, batch, episode, step = sample(replay, prob=0.5)
    relabeled = batch.relabeled
    assert np.isin(batch.discount[relabeled], [0.0, GAMMA]).all()
    real = rows(batch, episode, step, 0, 0)
    assert np.allclose(batch.discount[real], 0.125)


def test_her_max_ratio_caps_the_relabeled_share():
    replay = ReplayConfig(n_step=3)
    goals = HindsightGoals.from_config(HerConfig(replay_k=4, max_ratio=0.25))  # 4/5, capped
    _, batch, _, _ = sample(replay, prob=goals.relabel_prob, n=20_000)
    assert abs(batch.relabeled.mean() - 0.25) < 0.02


def test_the_whole_window_takes_one_batched_reward_call():
    calls = []

    def spy(achieved, goal, info):
        calls.append(achieved.shape[0])
        return exact_match_reward(achieved, goal, info)

    storage = tagged_storage([5, 3], horizon=6)
    sampler = HerSampler(
        goals=HindsightGoals("future", 0.8),
        target=target_for(ReplayConfig(n_step=4), GoalReward(spy), GAMMA),
    )
    sampler.sample(storage, 64, np.random.default_rng(0))
    assert calls == [64 * 4]


def value(observation: np.ndarray) -> np.ndarray:
    """A made-up V'(s) of the tagged states, for the lambda-return checks."""
    return -(1.0 + 0.3 * observation[..., 1] + 0.1 * observation[..., 0])


def brute_force_lambda(storage, e, t, goal, lam, n, terminal_rule) -> float:
    """sum_k w_k (R_k + gamma^k V(s_{t+k})) with w_k = lam^(k-1) over the valid k, normalised."""
    targets, weights, ret = [], [], 0.0
    for k in range(1, n + 1):
        j = t + k - 1
        if j >= storage.length[e]:
            break
        achieved = storage.achieved_goal[e, j + 1]
        ret += GAMMA ** (k - 1) * float(exact_match_reward(achieved[None], goal[None], {})[0])
        done = bool(terminal_rule(achieved[None], goal[None], {})[0])
        bootstrap = 0.0 if done else GAMMA**k * float(value(storage.observation[e, j + 1]))
        targets.append(ret + bootstrap)
        weights.append(lam ** (k - 1))
        if done:
            break
    return float(np.dot(weights, targets) / np.sum(weights))


@pytest.mark.parametrize("lam", [0.0, 0.7, 1.0])
def test_lambda_return_equals_a_brute_force_sum_over_k_step_targets(lam):
    replay = ReplayConfig(n_step=3, n_step_mode="lambda", td_lambda=lam)
    storage, batch, episode, step = sample(replay, prob=0.6, n=300)
    assert batch.next_observation.shape == (300, 3, 2) and batch.discount.shape == (300, 3)
    next_value = torch.as_tensor(value(batch.next_observation).reshape(-1, 1))
    target = td_target(
        torch.as_tensor(batch.reward)[:, None], torch.as_tensor(batch.discount), next_value, None
    )[:, 0].numpy()
    expected = [
        brute_force_lambda(storage, e, t, g, lam, 3, reached)
        for e, t, g in zip(episode, step, batch.goal, strict=True)
    ]
    np.testing.assert_allclose(target, expected, rtol=1e-5, atol=1e-6)


def test_lambda_zero_is_the_one_step_target():
    replay = ReplayConfig(n_step=3, n_step_mode="lambda", td_lambda=0.0)
    _, batch, _, _ = sample(replay, prob=0.6, n=200)
    assert (batch.discount[:, 1:] == 0).all()
    assert np.isin(batch.discount[:, 0], [0.0, GAMMA]).all()


def test_bad_replay_values_are_refused_with_the_field_name():
    with pytest.raises(ConfigError, match="replay.n_step"):
        ReplayConfig(n_step=0)
    with pytest.raises(ConfigError, match="her.max_ratio"):
        HerConfig(max_ratio=1.5)
    with pytest.raises(ConfigError, match="reward_mode = per_dimension"):
        ReplayConfig(vector_reward="m:f")

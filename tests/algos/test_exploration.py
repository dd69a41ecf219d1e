"""Exploration is a separate piece: the rollout asks it once per step for all envs and tells
it when episodes start; evaluation never touches it."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from hindsight.algos.exploration import GaussianExploration, OrnsteinUhlenbeck
from hindsight.algos.factory import build_exploration
from hindsight.config import ConfigError, TrainConfig, replace
from hindsight.envs import inspect_goal_env
from hindsight.training.rollout import collect_episodes, evaluate
from tests.envs.test_goal_adapter import HORIZON, GoRight, line_goal_env
from tests.helpers import BOX_INFO
from tests.toy_envs import PointGoalEnv


class Spy:
    """Counts the rollout's calls and always picks action 2 (+1)."""

    def __init__(self) -> None:
        self.selects = 0
        self.resets: list[np.ndarray] = []

    def select(self, actor, observation, goal, rng):
        self.selects += 1
        return np.full((observation.shape[0], 1), 2.0, np.float32)

    def reset(self, mask):
        self.resets.append(mask.copy())

    def metrics(self):
        return {}

    def state_dict(self):
        return {}

    def load_state_dict(self, state):
        pass


def envs_and_info(n: int = 3):
    envs = gym.vector.SyncVectorEnv([lambda: line_goal_env(goals=(5.0,))] * n)
    return envs, inspect_goal_env(line_goal_env(), horizon=HORIZON)


def test_the_rollout_resets_exploration_for_every_env_then_asks_once_per_step():
    envs, info = envs_and_info()
    spy = Spy()
    batch, _ = collect_episodes(envs, GoRight(), info, spy, np.random.default_rng(0), seed=0)
    assert len(spy.resets) == 1 and spy.resets[0].tolist() == [True] * 3
    assert spy.selects == int(batch.length.max())


def test_evaluation_acts_deterministically_without_exploration():
    envs, info = envs_and_info()
    stats = evaluate(envs, GoRight(), info, 5, np.random.default_rng(0), seed=0)
    assert stats.success_rate == 1.0 and np.all(stats.lengths == 5)


def test_gaussian_noise_stays_in_the_unit_box_and_random_eps_one_is_uniform(rng):
    class Zero:
        def act(self, observation, goal):
            return np.zeros((observation.shape[0], 2))

    obs = np.zeros((4000, 1))
    noisy = GaussianExploration(noise_eps=5.0, random_eps=0.0).select(Zero(), obs, obs, rng)
    assert np.all(np.abs(noisy) <= 1.0) and np.mean(np.abs(noisy) == 1.0) > 0.5
    uniform = GaussianExploration(noise_eps=0.0, random_eps=1.0).select(Zero(), obs, obs, rng)
    assert abs(uniform.mean()) < 0.05 and abs(np.var(uniform) - 1 / 3) < 0.02


def test_ou_noise_reaches_its_exact_discrete_stationary_variance():
    theta, sigma = 0.15, 0.3
    ou = OrnsteinUhlenbeck(theta, sigma, dt=1.0)
    rng = np.random.default_rng(0)
    for _ in range(200):  # burn in: ~30 correlation times of 1 / theta steps
        ou.step((4000, 1), rng)
    samples = np.concatenate([ou.step((4000, 1), rng) for _ in range(20)])
    exact = sigma**2 / (1.0 - (1.0 - theta) ** 2)  # dt = 1: a = 1 - theta
    assert abs(np.var(samples) - exact) / exact < 0.05
    assert abs(ou.stationary_std**2 - exact) < 1e-12
    # and correlated in time: corr(x_t, x_t+1) = 1 - theta
    after = ou.step((4000, 1), rng)[:, 0]
    assert abs(np.corrcoef(samples[-4000:, 0], after)[0, 1] - (1 - theta)) < 0.03


def test_ou_variance_tends_to_the_continuous_sigma2_over_2theta_for_small_dt():
    ou = OrnsteinUhlenbeck(theta=0.5, sigma=0.4, dt=1e-3)
    assert abs(ou.stationary_std**2 - 0.4**2 / (2 * 0.5)) < 1e-3 * 0.16


def test_ou_restarts_only_the_envs_whose_episode_starts(rng):
    ou = OrnsteinUhlenbeck(0.15, 0.3)
    for _ in range(10):
        ou.step((3, 2), rng)
    assert ou.state is not None
    before = ou.state.copy()
    ou.reset(np.array([True, False, True]))
    assert np.all(ou.state[[0, 2]] == 0.0) and np.array_equal(ou.state[1], before[1])


def test_the_rollout_restarts_ou_at_every_episode(rng):
    class Still:
        def act(self, observation, goal):
            return np.zeros((observation.shape[0], 2), np.float32)

    envs = gym.vector.SyncVectorEnv([PointGoalEnv] * 3)
    info = inspect_goal_env(PointGoalEnv(), horizon=10)
    ou = OrnsteinUhlenbeck(0.15, 0.3)
    collect_episodes(envs, Still(), info, ou, rng, seed=0)
    assert np.all(ou.state != 0.0)
    first_noise = []
    step = ou.step

    def spy(shape, rng):
        assert ou.state is not None
        first_noise.append(ou.state.copy())
        return step(shape, rng)

    ou.step = spy  # type: ignore[method-assign]
    collect_episodes(envs, Still(), info, ou, rng, seed=1)
    assert np.all(first_noise[0] == 0.0)  # the next episodes start from zero noise


def test_ou_and_noisy_are_refused_for_learners_that_explore_their_own_way():
    for algo, kind in (("sac", "ou"), ("td3", "noisy")):
        with pytest.raises(ConfigError, match=f"exploration.kind={kind}"):
            replace(TrainConfig(), {"algo": algo, "exploration.kind": kind})
    config = replace(TrainConfig(), {"algo": "td3", "exploration.kind": "ou"})
    assert isinstance(build_exploration(config, BOX_INFO), OrnsteinUhlenbeck)

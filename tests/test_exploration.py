"""Exploration is a separate piece: the rollout asks it once per step for all envs and tells
it when episodes start; evaluation never touches it."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from hindsight.envs import inspect_goal_env
from hindsight.exploration import GaussianExploration
from hindsight.rollout import collect_episodes, evaluate
from tests.envs.test_goal_adapter import HORIZON, GoRight, line_goal_env


class Spy:
    """Counts the rollout's calls and always picks action 2 (+1)."""

    def __init__(self) -> None:
        self.selects, self.resets = 0, []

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

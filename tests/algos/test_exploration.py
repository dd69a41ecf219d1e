"""Exploration is a separate piece: the rollout asks it once per step for all envs and tells
it when episodes start; evaluation never touches it."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from hindsight.algos.exploration import (
    GaussianExploration,
    OrnsteinUhlenbeck,
    RandomStart,
    Stateless,
)
from hindsight.algos.factory import build_exploration, random_rows
from hindsight.cli import main
from hindsight.config import ConfigError, TrainConfig, replace
from hindsight.envs import inspect_goal_env
from hindsight.runio.checkpoint import load_checkpoint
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


class Constant(Stateless):
    """An inner exploration that always answers `value`, and counts its calls."""

    def __init__(self, value: float, dim: int) -> None:
        self.value, self.dim, self.calls = value, dim, 0

    def select(self, actor, observation, goal, rng):
        self.calls += 1
        return np.full((observation.shape[0], self.dim), self.value)

    def state_dict(self):
        return {"calls": self.calls}

    def load_state_dict(self, state):
        self.calls = state["calls"]


def test_random_first_steps_act_uniformly_then_hand_over_to_the_learners_exploration(rng):
    inner = Constant(5.0, dim=2)  # outside [-1, 1]: no random row can look like it
    start = RandomStart(inner, rows=7, action_dim=2)
    observation, goal = np.zeros((3, 4)), np.zeros((3, 2))
    first = [start.select(None, observation, goal, rng) for _ in range(2)]
    assert inner.calls == 0
    assert all(np.all(np.abs(u) <= 1.0) and u.shape == (3, 2) for u in first)
    mixed = start.select(None, observation, goal, rng)  # 1 random row left of the 7
    assert np.all(np.abs(mixed[0]) <= 1.0) and np.all(mixed[1:] == 5.0)
    assert np.all(start.select(None, observation, goal, rng) == 5.0) and inner.calls == 2
    many = RandomStart(inner, 3000, 2).select(None, np.zeros((3000, 4)), goal, rng)
    assert abs(many.mean()) < 0.05 and abs(many.std() - 1 / np.sqrt(3)) < 0.02  # U(-1, 1)


def test_random_first_steps_draw_discrete_actions_as_indices(rng):
    start = RandomStart(Constant(0.0, 1), rows=4000, action_dim=1, num_actions=3)
    u = start.select(None, np.zeros((4000, 2)), np.zeros((4000, 2)), rng)
    assert u.shape == (4000, 1) and set(np.unique(u)) == {0.0, 1.0, 2.0}


def test_random_first_steps_resume_where_the_checkpoint_left_them(rng):
    start = RandomStart(Constant(0.0, 1), rows=10, action_dim=1)
    start.select(None, np.zeros((4, 1)), np.zeros((4, 1)), rng)
    state = start.state_dict()
    again = RandomStart(Constant(0.0, 1), rows=10, action_dim=1)
    again.load_state_dict(state)
    assert again.left == 6 and again.state_dict() == state


def test_random_steps_are_counted_over_all_ranks_and_the_steps_already_done():
    config = replace(TrainConfig(), {"algo": "td3", "exploration.random_steps": 1001})
    assert random_rows(config, world_size=1) == 1001
    assert random_rows(config, world_size=2) == 501  # rounded up: no rank comes up short
    assert random_rows(config, world_size=2, env_steps=1000) == 1
    assert random_rows(config, world_size=1, env_steps=5000) == 0
    built = build_exploration(config, BOX_INFO)
    assert isinstance(built, RandomStart) and isinstance(built.inner, GaussianExploration)
    plain = replace(TrainConfig(), {"algo": "td3"})
    assert isinstance(build_exploration(plain, BOX_INFO), GaussianExploration)  # 0: unwrapped


def test_random_first_steps_are_refused_to_on_policy_learners():
    for algo in ("ppo", "coop"):
        with pytest.raises(
            ConfigError, match=f"random_steps > 0 is not supported with algo {algo}"
        ):
            replace(TrainConfig(), {"algo": algo, "exploration.random_steps": 100})


def test_a_run_saves_the_random_steps_left_and_a_resume_finishes_them(tmp_path):
    out = tmp_path / "run"
    line = ["--env", "tests.envs.synthetic:LineGoalEnv", "--algo", "dqn", "--num-envs", "2"]
    small = ["--cycles-per-epoch", "2", "--eval-episodes", "2", "--progress", "lines"]
    args = ["--set", "exploration.random_steps=100", "--out", str(out), "--total-steps", "60"]
    assert main(["train", *line, *small, *args]) == 0
    saved = load_checkpoint(out / "checkpoint.pt")
    done = saved["counters"]["env_steps"]
    assert 0 < done < 100 and saved["exploration"]["random_left"] == 100 - done
    assert saved["exploration"]["inner"]["steps"] == 0  # epsilon's clock has not started
    assert main(["train", "--resume", str(out), "--total-steps", "200"]) == 0
    saved = load_checkpoint(out / "checkpoint.pt")
    done = saved["counters"]["env_steps"]
    assert saved["exploration"]["random_left"] <= 0
    assert saved["exploration"]["inner"]["steps"] == done - 100  # the rows after the random ones

"""GoalAdapter: any gymnasium env becomes a goal env; MountainCar built with it (SPEC 3)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from hindsight.algos.exploration import GaussianExploration
from hindsight.algos.factory import build_learner
from hindsight.config import TrainConfig
from hindsight.envs import GoalAdapter, at_least, inspect_goal_env, make_env, within_distance
from hindsight.envs.state import generator_states, restore_generator_states
from hindsight.goal_functions import BatchTerminated
from hindsight.replay import EpisodeStorage, HerSampler
from hindsight.replay.relabel import HindsightGoals
from hindsight.replay.rewards import GoalReward
from hindsight.replay.target import OneStepTarget
from hindsight.replay.termination import TerminationRule, terminated_by
from hindsight.training.rollout import collect_episodes
from tests.helpers import plain_her

HORIZON = 8


class LineEnv(gym.Env):
    """x on a line, actions 0/1/2 move it by -1/0/+1; never terminates by itself."""

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(self) -> None:
        self.observation_space = gym.spaces.Box(-20.0, 20.0, (1,), np.float32)
        self.action_space = gym.spaces.Discrete(3)
        self.x = 0.0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x = 0.0
        return np.array([self.x], np.float32), {}

    def step(self, action):
        self.x += float(action) - 1.0
        return np.array([self.x], np.float32), 0.0, False, False, {}


def line_goal_env(goals=(3.0,), terminate_on_success=True, tolerance=0.5) -> GoalAdapter:
    return GoalAdapter(
        gym.wrappers.TimeLimit(LineEnv(), HORIZON),
        achieved_goal=lambda obs: obs[..., :1],
        sample_goal=lambda rng: np.array([rng.choice(goals)], np.float32),
        goal_space=gym.spaces.Box(-20.0, 20.0, (1,), np.float32),
        success=within_distance(tolerance),
        terminate_on_success=terminate_on_success,
    )


class GoRight:
    """A scripted 'learner' for the rollout: always action 2 (+1)."""

    def act(self, observation, goal):
        return np.full((observation.shape[0], 1), 2.0, np.float32)


def test_rewards_and_success_on_a_hand_made_trajectory():
    env = line_goal_env()
    obs, info = env.reset(seed=0)
    assert obs["desired_goal"][0] == 3.0 and info["is_success"] == 0.0
    steps = [env.step(2) for _ in range(3)]
    assert [s[1] for s in steps] == [-1.0, -1.0, 0.0]
    assert [s[2] for s in steps] == [False, False, True]
    assert [s[4]["is_success"] for s in steps] == [0.0, 0.0, 1.0]
    np.testing.assert_array_equal(steps[-1][0]["achieved_goal"], [3.0])


def test_success_uses_the_tolerance():
    env = line_goal_env(goals=(3.0,), tolerance=1.0)
    env.reset(seed=0)
    env.step(2)
    _, reward, terminated, _, info = env.step(2)  # x = 2, within 1.0 of 3
    assert (reward, terminated, info["is_success"]) == (0.0, True, 1.0)
    achieved, desired = np.array([[0.5], [0.49], [0.7]]), np.array([[0.5], [0.5], [0.6]])
    np.testing.assert_array_equal(at_least()(achieved, desired), [True, False, True])
    np.testing.assert_array_equal(at_least(0.02)(achieved, desired), [True, True, True])


def test_without_terminate_on_success_the_episode_runs_to_the_time_limit():
    env = line_goal_env(terminate_on_success=False)
    env.reset(seed=0)
    out = [env.step(2) for _ in range(HORIZON)]
    assert not any(o[2] for o in out) and out[-1][3]
    assert out[2][4]["is_success"] == 1.0  # passed through the goal at x = 3
    assert not env.compute_terminated(np.array([[3.0]]), np.array([[3.0]]), {}).any()


def test_vectorised_compute_reward_and_inspection():
    env = line_goal_env()
    info = inspect_goal_env(env, horizon=HORIZON)
    assert (info.obs_dim, info.goal_dim, info.discrete_actions) == (1, 1, 3)
    achieved = np.arange(6, dtype=np.float32).reshape(6, 1)
    np.testing.assert_array_equal(
        env.compute_reward(achieved, np.full((6, 1), 3.0), {}), [-1, -1, -1, 0, -1, -1]
    )


def collect_variable_length(seed: int = 0) -> tuple[EpisodeStorage, np.ndarray]:
    """Episodes that go right from 0 and stop at goals 2, 3 or 5: lengths 2, 3 or 5 of T=8."""
    envs = gym.vector.SyncVectorEnv([lambda: line_goal_env(goals=(2.0, 3.0, 5.0))] * 12)
    info = inspect_goal_env(line_goal_env(), horizon=HORIZON)
    batch, _ = collect_episodes(envs, GoRight(), info, None, np.random.default_rng(seed), seed)
    storage = EpisodeStorage(12, HORIZON, 1, 1, 1)
    rows = storage.add(batch)
    return storage, rows


def test_variable_length_episodes_relabel_only_within_their_real_length():
    storage, rows = collect_variable_length()
    lengths = storage.length[rows]
    assert set(lengths.tolist()) == {2, 3, 5}
    np.testing.assert_array_equal(lengths, storage.desired_goal[rows, 0, 0])
    sampler = plain_her(line_goal_env().compute_reward, "future", 1.0, gamma=0.9)
    rng = np.random.default_rng(1)
    for row in rows:
        batch = sampler.sample(storage, 200, rng, episodes=np.array([row]))
        x = batch.observation[:, 0]  # x_t = t on these episodes
        # Transitions come from real steps 0..length-1, never from the padding after the end.
        assert x.max() < storage.length[row] and x.min() >= 0
        assert np.all(batch.goal[:, 0] >= x + 1)
        assert np.all(batch.goal[:, 0] <= storage.length[row])


def test_termination_is_recomputed_for_relabeled_goals():
    storage, _ = collect_variable_length()
    env = line_goal_env()
    sampler = HerSampler(
        goals=HindsightGoals("future", 0.8),
        target=OneStepTarget(
            GoalReward(env.compute_reward), 0.9, terminated_by(env.compute_terminated)
        ),
    )
    batch = sampler.sample(storage, 2000, np.random.default_rng(2))
    reached = np.abs(batch.next_observation[:, 0] - batch.goal[:, 0]) <= 0.5
    # Terminal exactly where s_{t+1} reaches the goal in use, whether real or relabeled: a
    # relabeled goal passed mid-episode ends it there, the real goal's end does not carry over.
    np.testing.assert_array_equal(batch.terminated, reached)
    np.testing.assert_array_equal(batch.reward, reached.astype(np.float32) - 1.0)
    assert (batch.terminated & batch.relabeled).any()
    assert (~batch.terminated & batch.relabeled).any()
    stored_end = storage.terminated[: storage.size].any(1)
    assert stored_end.all()  # every stored episode really ended on success


def test_a_hand_built_sampler_checks_a_scalar_compute_terminated_before_spreading_it():
    """The same episodes with a compute_terminated that reduces over the whole batch (a norm
    without an axis): HerSampler, used directly, finds the scalar contradicted by the rows and
    asks row by row, so termination is still exact for every goal."""
    storage, _ = collect_variable_length()
    env = line_goal_env()

    def batch_norm(achieved, desired, info):
        return bool(np.linalg.norm(achieved - desired) <= 0.5)

    done = BatchTerminated(batch_norm)
    sampler = HerSampler(
        goals=HindsightGoals("future", 0.8),
        target=OneStepTarget(GoalReward(env.compute_reward), 0.9, TerminationRule("env", done)),
    )
    batch = sampler.sample(storage, 500, np.random.default_rng(2))
    reached = np.abs(batch.next_observation[:, 0] - batch.goal[:, 0]) <= 0.5
    np.testing.assert_array_equal(batch.terminated, reached)
    assert reached.any() and not reached.all()
    assert done.rowwise


def test_adapter_rejects_what_it_cannot_wrap():
    dict_env = make_env("BitFlipping-v0", {"n_bits": 3})
    with pytest.raises(ValueError, match="FlattenObservation"):
        GoalAdapter(
            dict_env,
            achieved_goal=lambda o: o,
            sample_goal=lambda rng: np.zeros(3),
            goal_space=gym.spaces.Box(0.0, 1.0, (3,)),
            success=within_distance(0.1),
        )
    with pytest.raises(ValueError, match=r"obs\[\.\.\., i\]"):
        GoalAdapter(
            LineEnv(),
            achieved_goal=lambda o: o[0],  # indexes the batch, not the features
            sample_goal=lambda rng: np.zeros(1),
            goal_space=gym.spaces.Box(-1.0, 1.0, (1,)),
            success=within_distance(0.1),
        )


def test_mountain_car_goal_is_the_original_task_with_a_sparse_reward():
    env = make_env("MountainCarGoal-v0")
    info = inspect_goal_env(env)
    assert (info.horizon, info.discrete_actions, info.obs_dim, info.goal_dim) == (200, 3, 2, 1)
    obs, _ = env.reset(seed=0)
    assert obs["desired_goal"][0] == pytest.approx(0.5)
    car: Any = env.unwrapped
    car.env.state = np.array([0.49, 0.05])
    obs, reward, terminated, _, step_info = env.step(2)
    assert obs["achieved_goal"][0] >= 0.5
    assert (reward, terminated, step_info["is_success"]) == (0.0, True, 1.0)
    np.testing.assert_array_equal(
        car.compute_reward(np.array([[0.5], [0.4999]]), np.array([[0.5], [0.5]]), {}), [0.0, -1.0]
    )


def test_mountain_car_multi_goal_and_velocity_goals():
    env = make_env("MountainCarGoal-v0", {"goal_range": [-0.2, 0.4], "goal_velocity": True})
    assert inspect_goal_env(env).goal_dim == 2
    goals = np.array([env.reset(seed=s)[0]["desired_goal"] for s in range(30)])
    assert np.all((goals[:, 0] >= -0.2) & (goals[:, 0] <= 0.4)) and goals[:, 0].std() > 0.1
    np.testing.assert_array_equal(goals[:, 1], 0.0)  # MountainCar's own goal velocity
    car: Any = env.unwrapped
    achieved = np.array([[0.3, 0.01], [0.3, -0.01]])
    success = car.compute_terminated(achieved, np.array([[0.3, 0.0], [0.3, 0.0]]), {})
    np.testing.assert_array_equal(success, [True, False])
    with pytest.raises(ValueError, match="leaves the track"):
        make_env("MountainCarGoal-v0", {"goal_range": [0.0, 0.9]})


def test_the_raw_car_stopping_at_its_own_goal_does_not_end_a_farther_goal():
    env = make_env("MountainCarGoal-v0", {"goal_position": 0.55})
    env.reset(seed=0)
    car: Any = env.unwrapped
    car.env.state = np.array([0.5, 0.02])
    _, reward, terminated, _, _ = env.step(2)  # past the raw env's 0.5, short of 0.55
    assert (reward, terminated) == (-1.0, False)


def test_continuous_mountain_car_trains_with_ddpg_not_dqn():
    env = make_env("MountainCarContinuousGoal-v0")
    info = inspect_goal_env(env)
    assert info.discrete_actions is None and info.horizon == 999
    assert env.reset(seed=0)[0]["desired_goal"][0] == pytest.approx(0.45)
    ddpg = build_learner(TrainConfig(env_id="MountainCarContinuousGoal-v0", algo="ddpg"), info)
    u = GaussianExploration(0.2, 0.3).select(
        ddpg.policy(), np.zeros((4, 2)), np.zeros((4, 1)), np.random.default_rng(0)
    )
    action = info.action_to_env(u)
    assert action.shape == (4, 1) and np.all(np.abs(action) <= 1.0)
    with pytest.raises(ValueError, match="--algo ddpg"):
        build_learner(TrainConfig(env_id="MountainCarContinuousGoal-v0", algo="dqn"), info)


def test_generators_inside_an_adapted_env_are_saved_and_restored_for_resume():
    """The adapter is a plain Env holding the inner env: its generator (start states) must be
    captured too, or a resumed run's episodes start elsewhere than the uninterrupted run's."""
    envs = gym.vector.SyncVectorEnv([lambda: make_env("MountainCarGoal-v0")] * 2)
    envs.reset(seed=3)
    saved = generator_states(envs)
    assert saved is not None and all(len(found) >= 2 for found in saved)  # adapter + inner
    first = [envs.reset()[0]["observation"] for _ in range(3)]
    assert restore_generator_states(envs, saved)
    again = [envs.reset()[0]["observation"] for _ in range(3)]
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a, b)

"""Multi-reward critics: per-dimension sparse rewards recomputed for every sample's goal."""

from __future__ import annotations

import numpy as np
import pytest

from hindsight.config import ReplayConfig
from hindsight.config.checks import ConfigError
from hindsight.envs.bitflip import BitFlippingEnv
from hindsight.replay import EpisodeStorage, HerSampler
from hindsight.replay.relabel import HindsightGoals
from hindsight.replay.rewards import VectorReward, step_reward
from hindsight.replay.target import OneStepTarget, target_for
from hindsight.replay.vector_reward import build_vector_reward, per_dimension_reward
from hindsight.types import EpisodeBatch
from tests.helpers import tagged_storage


def one_bit_storage(rng: np.random.Generator) -> EpisodeStorage:
    n, T = 16, 4
    bits = rng.integers(0, 2, (n, T + 1, 1)).astype(np.float32)
    storage = EpisodeStorage(n, T, obs_dim=1, goal_dim=1, action_dim=1)
    storage.add(
        EpisodeBatch(
            bits,
            bits,
            rng.integers(0, 2, (n, T, 1)).astype(np.float32),
            np.zeros((n, T, 1), np.float32),
            np.zeros((n, T)),
            np.zeros((n, T), bool),
            np.full(n, T),
        )
    )
    return storage


@pytest.mark.parametrize("n_step", [1, 3])
def test_per_dimension_rewards_equal_compute_reward_at_one_dimension(n_step):
    env = BitFlippingEnv(n_bits=1)
    storage = one_bit_storage(np.random.default_rng(0))
    vector, dims = build_vector_reward(ReplayConfig(reward_mode="per_dimension"), goal_dim=1)
    assert dims == 1

    def draw(vector_reward):
        reward = step_reward(env.compute_reward, vector=vector_reward)
        sampler = HerSampler(
            goals=HindsightGoals("future", 0.8),
            target=target_for(ReplayConfig(n_step=n_step), reward, 0.9),
        )
        return sampler.sample(storage, 2000, np.random.default_rng(1))

    scalar, per_dim = draw(None), draw(vector)
    assert per_dim.reward.shape == (2000, 1)
    assert scalar.relabeled.any()
    np.testing.assert_array_equal(per_dim.reward[:, 0], scalar.reward)
    np.testing.assert_array_equal(per_dim.discount, scalar.discount)


def test_relabeled_goals_get_one_reward_per_reached_dimension(rng):
    storage = tagged_storage([5, 5], horizon=5)
    sampler = HerSampler(
        goals=HindsightGoals("future", 1.0),
        target=OneStepTarget(VectorReward(per_dimension_reward(0.01)), 0.9),
    )
    batch = sampler.sample(storage, 500, rng)
    episode, step = batch.observation[:, 0].astype(int), batch.observation[:, 1].astype(int)
    far = np.abs(storage.achieved_goal[episode, step + 1] - batch.goal) > 0.01
    expected = -far.astype(np.float32)
    np.testing.assert_array_equal(batch.reward, expected)
    # Same episode, later state: dimensions 0 (episode) and 2 (tag 0) always match.
    assert (batch.reward[:, [0, 2]] == 0).all() and (batch.reward[:, 1] == -1).any()


def gripper_and_object(achieved, goal, info):
    """A user vector reward: the first two goal coordinates and the last one separately."""
    a = np.linalg.norm(achieved[:, :2] - goal[:, :2], axis=-1) > 0.05
    b = np.abs(achieved[:, 2] - goal[:, 2]) > 0.05
    return -np.stack([a, b], -1).astype(np.float32)


def test_user_vector_reward_from_an_entry_point_sets_the_dimension():
    config = ReplayConfig(
        reward_mode="per_dimension",
        vector_reward="tests.replay.test_vector_reward:gripper_and_object",
    )
    fn, dims = build_vector_reward(config, goal_dim=3)
    assert dims == 2 and fn is gripper_and_object


def test_unloadable_vector_reward_names_the_fix():
    config = ReplayConfig(reward_mode="per_dimension", vector_reward="no_such_module:f")
    with pytest.raises(ConfigError, match="importable 'module:function'"):
        build_vector_reward(config, goal_dim=3)


def test_a_per_dimension_run_trains_and_its_saved_policy_loads_and_acts(tmp_path):
    from hindsight.config import TrainConfig, replace
    from hindsight.policy import load
    from hindsight.training.runs import train

    overrides = {
        "env_id": "BitFlipping-v0",
        "env_kwargs": {"n_bits": 3},
        "algo": "dqn",
        "total_steps": 96,
        "num_envs": 4,
        "batch_size": 16,
        "cycles_per_epoch": 4,
        "updates_per_cycle": 2,
        "eval_episodes": 2,
        "progress": "none",
        "out": str(tmp_path),
        "replay.reward_mode": "per_dimension",
        "replay.n_step": 2,
        "replay.n_step_mode": "lambda",
        "replay.prioritized": True,
    }
    train(replace(TrainConfig(), overrides))
    policy = load(tmp_path)
    action = policy.act({"observation": np.zeros(3), "desired_goal": np.ones(3)})
    assert int(action) in range(3)

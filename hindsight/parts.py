"""Build every part of a run from its config and seed it: the one place where seeding happens.

The trainer receives these parts built; tests and tools can build their own (a different
sampler, a learner on another device) and hand them over the same way.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from hindsight.algos.factory import build_exploration, build_learner, resolve_gamma
from hindsight.config import ConfigError, TrainConfig
from hindsight.envs import inspect_goal_env, make_env, make_vector_env
from hindsight.replay import EpisodeStorage, HerSampler
from hindsight.replay.rewards import SampleReward, build_sample_reward
from hindsight.replay.vector_reward import build_vector_reward
from hindsight.seeding import derive_seed
from hindsight.types import Exploration, GoalEnvInfo, Learner, LocalReducer, Reducer


@dataclass
class Parts:
    """Everything a run trains with; the trainer only schedules calls between them."""

    env_info: GoalEnvInfo
    envs: gym.vector.VectorEnv
    eval_envs: gym.vector.VectorEnv
    storage: EpisodeStorage
    sampler: HerSampler
    sample_reward: SampleReward | None
    """Shaped reward or count bonus used by the sampler; None keeps the env's own reward."""
    learner: Learner
    exploration: Exploration
    reducer: Reducer
    rng: np.random.Generator
    """Sampling, exploration and evaluation draws of this rank."""


def build_parts(config: TrainConfig, reducer: Reducer | None = None) -> Parts:
    reducer = reducer or LocalReducer()
    torch.set_num_threads(config.torch_threads)
    torch.manual_seed(derive_seed(config.seed, reducer.rank, "torch"))
    rng = np.random.default_rng(derive_seed(config.seed, reducer.rank, "sampling"))
    probe = make_env(config.env_id, config.env_kwargs)
    env_info = inspect_goal_env(probe, config.horizon)
    unwrapped: Any = probe.unwrapped

    def vector(num_envs: int) -> gym.vector.VectorEnv:
        return make_vector_env(
            config.env_id, num_envs, config.env_kwargs, config.vector_mode, config.single_goal
        )

    T = env_info.horizon
    sample_reward = build_sample_reward(config.reward, unwrapped.compute_reward)
    vector_reward, reward_dim = build_vector_reward(config.replay, env_info.goal_dim)
    if vector_reward is not None and sample_reward is not None:
        raise ConfigError(
            "replay.reward_mode per_dimension replaces the reward: drop reward.kind = shaped "
            "and reward.count_bonus, or use reward_mode scalar"
        )
    learner = build_learner(config, env_info, reducer.average_gradients, reward_dim)
    if reducer.world_size > 1:
        # Ranks are seeded apart, so their fresh networks differ: start from rank 0's.
        learner.load_state_dict(reducer.broadcast_state(learner.state_dict()))
    return Parts(
        env_info=env_info,
        envs=vector(config.num_envs),
        eval_envs=vector(min(config.num_envs, config.eval_episodes)),
        storage=EpisodeStorage(
            max(config.buffer_size // T, config.num_envs),
            T,
            env_info.obs_dim,
            env_info.goal_dim,
            env_info.action_dim,
        ),
        sampler=HerSampler(
            unwrapped.compute_reward,
            config.her.strategy,
            config.her.relabel_prob,
            getattr(unwrapped, "compute_terminated", None),
            transition_reward=sample_reward,
            gamma=resolve_gamma(config, T),
            replay=config.replay,
            vector_reward=vector_reward,
            fresh_episodes=config.replay.fresh_episodes
            or config.num_envs * config.episodes_per_cycle,
        ),
        sample_reward=sample_reward,
        learner=learner,
        exploration=build_exploration(config, env_info),
        reducer=reducer,
        rng=rng,
    )

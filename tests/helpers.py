"""Synthetic storage whose achieved goals name where they came from: (episode row, step)."""

from __future__ import annotations

from typing import cast

import numpy as np
import torch

from hindsight.algos.encoder import InputEncoder
from hindsight.algos.learner import LearnerSetup
from hindsight.goal_functions import EnvReward
from hindsight.replay import EpisodeStorage, HerSampler
from hindsight.replay.relabel import HindsightGoals
from hindsight.replay.rewards import GoalReward
from hindsight.replay.target import OneStepTarget
from hindsight.types import EpisodeBatch, GoalEnvInfo, TransitionBatch


def tagged_storage(lengths: list[int], horizon: int, capacity: int | None = None) -> EpisodeStorage:
    """achieved_goal[e, t] = (e, t, 0); desired_goal[e, t] = (e, -1, 1) so it is never achieved."""
    n = len(lengths)
    storage = EpisodeStorage(capacity or n, horizon, obs_dim=2, goal_dim=3, action_dim=1)
    e = np.arange(n, dtype=np.float32)[:, None]
    t = np.arange(horizon + 1, dtype=np.float32)[None, :]
    shape = (n, horizon + 1)
    achieved = np.stack([np.broadcast_to(e, shape), np.broadcast_to(t, shape), np.zeros(shape)], -1)
    desired = np.zeros((n, horizon, 3), np.float32)
    desired[..., 0] = e
    desired[..., 1] = -1.0
    desired[..., 2] = 1.0
    storage.add(
        EpisodeBatch(
            observation=achieved[..., :2].astype(np.float32),
            achieved_goal=achieved.astype(np.float32),
            desired_goal=desired,
            action=np.zeros((n, horizon, 1), np.float32),
            success=np.zeros((n, horizon), np.float32),
            terminated=np.zeros((n, horizon), np.bool_),
            length=np.asarray(lengths, np.int64),
        )
    )
    return storage


def exact_match_reward(achieved: np.ndarray, desired: np.ndarray, info: object) -> np.ndarray:
    """0 when the goal equals the achieved goal, else -1 (vectorised, like Fetch's)."""
    return -(np.linalg.norm(achieved - desired, axis=-1) > 1e-6).astype(np.float32)


def plain_her(
    compute_reward: EnvReward, strategy: str = "future", relabel_prob: float = 0.8, gamma=0.98
) -> HerSampler:
    """The paper's sampler: uniform draws, `strategy` goals for a share `relabel_prob` of
    each batch, one-step targets of the env's reward `compute_reward`."""
    return HerSampler(
        goals=HindsightGoals(strategy, relabel_prob),
        target=OneStepTarget(GoalReward(compute_reward), gamma),
    )


def make_learner(cls, config, info, gamma: float = 0.9):
    """A learner built as the factory builds it: a fresh encoder, and targets clipped to
    [-1/(1-gamma), 0] when the section's clip_target is on."""
    encoder = InputEncoder(info.obs_dim, info.goal_dim)
    bounds = (-1.0 / (1.0 - gamma), 0.0) if config.clip_target else None
    return cls(config, LearnerSetup(info, encoder, bounds))


def with_discount(batch_fields: dict, gamma: float = 0.9) -> TransitionBatch:
    """A TransitionBatch whose discount is gamma, or 0 where terminated (as the sampler's)."""
    terminated = np.asarray(batch_fields["terminated"], np.bool_)
    discount = np.where(terminated, 0.0, gamma).astype(np.float32)
    return TransitionBatch(**batch_fields, discount=discount)


BOX_INFO = GoalEnvInfo(
    obs_dim=3,
    goal_dim=2,
    action_dim=2,
    horizon=10,
    action_low=np.array([-2.0, 0.0], np.float32),
    action_high=np.array([2.0, 1.0], np.float32),
    discrete_actions=None,
)
"""A small continuous-action goal env's dimensions, for learner unit tests."""

FETCH_PUSH_INFO = GoalEnvInfo(
    obs_dim=25,
    goal_dim=3,
    action_dim=4,
    horizon=50,
    action_low=-np.ones(4, np.float32),
    action_high=np.ones(4, np.float32),
    discrete_actions=None,
)
"""FetchPush-v4's dimensions, for tests at Fetch's sizes without the env."""

ANY_ACTION_BOUND = np.zeros(1, np.float32)
"""A GoalEnvInfo's action_low or action_high in tests that never read them."""


def random_batch(rng: np.random.Generator, n: int = 32, gamma: float = 0.9) -> TransitionBatch:
    """Random rows for BOX_INFO, half of them rewarded -1, none terminal."""
    low, high = BOX_INFO.action_low, BOX_INFO.action_high
    return with_discount(
        dict(
            observation=rng.normal(size=(n, 3)).astype(np.float32),
            goal=rng.normal(size=(n, 2)).astype(np.float32),
            action=rng.uniform(low, high, (n, 2)).astype(np.float32),
            reward=-(rng.random(n) < 0.5).astype(np.float32),
            next_observation=rng.normal(size=(n, 3)).astype(np.float32),
            terminated=np.zeros(n, np.bool_),
            relabeled=np.zeros(n, np.bool_),
        ),
        gamma,
    )


def flat(module: torch.nn.Module) -> torch.Tensor:
    return torch.cat([p.detach().flatten() for p in module.parameters()]).clone()


def constant(module: torch.nn.Module, value: float) -> None:
    """Make an MLP output `value` everywhere (last layer zero weights, bias value)."""
    assert isinstance(module, torch.nn.Sequential), "an MLP, not a critic ensemble"
    last = cast(torch.nn.Linear, module[-1])
    with torch.no_grad():
        last.weight.zero_()
        last.bias.fill_(value)

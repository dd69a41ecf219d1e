"""The learners' typed seams for the replay options: importance weights and per-sample
TD errors, K bootstrap points (lambda-returns) and D reward dimensions (multi-reward)."""

from __future__ import annotations

import copy
import dataclasses
from typing import cast

import numpy as np
import pytest
import torch
from torch import nn

from hindsight.algos.ddpg import DDPG
from hindsight.algos.dqn import DQN
from hindsight.algos.encoder import InputEncoder
from hindsight.algos.learner import LearnerSetup
from hindsight.algos.losses import weighted_td_loss
from hindsight.algos.sac import SAC
from hindsight.algos.td3 import TD3
from hindsight.config import DDPGConfig, DQNConfig, SACConfig, TD3Config
from hindsight.types import GoalEnvInfo
from tests.helpers import BOX_INFO, make_learner, random_batch

DISCRETE = GoalEnvInfo(2, 2, 1, 10, np.zeros(1, np.float32), np.full(1, 2.0, np.float32), 3)
BOX = [
    (DDPG, DDPGConfig(hidden_sizes=(16,))),
    (TD3, TD3Config(hidden_sizes=(16,), policy_delay=1)),
    (SAC, SACConfig(hidden_sizes=(16,))),
]


def test_weighted_td_loss_scales_each_sample_and_reports_its_error():
    q = torch.tensor([[1.0], [2.0]])
    target = torch.zeros(2, 1)
    loss, td = weighted_td_loss(q, target, torch.tensor([[1.0], [0.5]]))
    assert loss.item() == pytest.approx((1 * 1 + 0.5 * 4) / 2)
    assert td.tolist() == [1.0, 2.0]


def dqn_batch(rng, n=16, reward_dim=1):
    batch = random_batch(rng, n)
    reward = batch.reward if reward_dim == 1 else np.repeat(batch.reward[:, None], reward_dim, 1)
    return dataclasses.replace(
        batch,
        observation=batch.observation[:, :2],
        goal=batch.goal,
        next_observation=batch.next_observation[:, :2],
        action=rng.integers(0, 3, (n, 1)).astype(np.float32),
        reward=reward,
    )


@pytest.mark.parametrize("kind", ["dqn", *[cls.__name__ for cls, _ in BOX]])
def test_weights_of_one_give_the_unweighted_update(kind, rng):
    if kind == "dqn":
        learner = make_learner(DQN, DQNConfig(hidden_sizes=(16,)), DISCRETE)
        batch = dqn_batch(rng)
    else:
        cls, config = next((c, cfg) for c, cfg in BOX if c.__name__ == kind)
        learner = make_learner(cls, config, BOX_INFO)
        batch = random_batch(rng, 16)
    twin = copy.deepcopy(learner)
    torch.manual_seed(0)
    plain = learner.update(batch)
    torch.manual_seed(0)
    weighted = twin.update(dataclasses.replace(batch, weight=np.ones(16, np.float32)))
    key = "q_loss" if kind == "dqn" else "critic_loss"
    assert weighted[key] == pytest.approx(plain[key], rel=1e-5)
    assert twin.td_errors().shape == (16,) and (twin.td_errors() >= 0).all()


def test_zero_weight_samples_do_not_move_the_critic(rng):
    learner = make_learner(DQN, DQNConfig(hidden_sizes=(16,)), DISCRETE)
    batch = dqn_batch(rng)
    zero = dataclasses.replace(batch, weight=np.zeros(16, np.float32))
    before = [p.detach().clone() for p in learner.q.parameters()]
    learner.update(zero)
    for old, new in zip(before, learner.q.parameters(), strict=True):
        torch.testing.assert_close(old, new.detach())


def test_dqn_with_d_outputs_ranks_actions_by_their_mean(rng):
    learner = make_learner(DQN, DQNConfig(hidden_sizes=(16,)), DISCRETE, gamma=0.9)
    wide = DQN(
        DQNConfig(hidden_sizes=(16,)), LearnerSetup(DISCRETE, InputEncoder(2, 2), reward_dim=2)
    )
    assert wide.q[-1].out_features == 3 * 2 and learner.q[-1].out_features == 3
    head = cast(nn.Linear, wide.q[-1])
    with torch.no_grad():  # action 0: (1, -3), action 1: (0, 0), action 2: (2, -1)
        head.weight.zero_()
        head.bias.copy_(torch.tensor([1.0, -3.0, 0.0, 0.0, 2.0, -1.0]))
    obs = rng.normal(size=(4, 2)).astype(np.float32)
    assert (wide.policy().act(obs, obs) == 2).all()  # means -1, 0, 0.5
    metrics = wide.update(dqn_batch(rng, reward_dim=2))
    assert np.isfinite(metrics["q_loss"])


@pytest.mark.parametrize(("cls", "config"), BOX)
def test_box_critics_with_d_outputs_learn_from_vector_rewards(cls, config, rng):
    learner = cls(config, LearnerSetup(BOX_INFO, InputEncoder(3, 2), (-10.0, 0.0), reward_dim=3))
    batch = random_batch(rng, 16)
    batch = dataclasses.replace(batch, reward=np.repeat(batch.reward[:, None], 3, 1))
    metrics = learner.update(batch)
    assert np.isfinite(metrics["critic_loss"]) and np.isfinite(metrics["actor_loss"])


def constant_critic(net: nn.Sequential, value: float) -> None:
    last = cast(nn.Linear, net[-1])
    with torch.no_grad():
        last.weight.zero_()
        last.bias.fill_(value)


def test_k_bootstrap_points_give_the_weighted_sum_target(rng):
    """DDPG with a constant target critic V' = -2: target = r + sum_k discount_k * (-2)."""
    learner = make_learner(DDPG, DDPGConfig(hidden_sizes=(16,), clip_target=False), BOX_INFO)
    constant_critic(learner.critic_target, -2.0)
    constant_critic(learner.critic, 0.0)
    batch = random_batch(rng, 8)
    discount = rng.uniform(0, 0.5, (8, 3)).astype(np.float32)
    lam = dataclasses.replace(
        batch,
        next_observation=np.repeat(batch.next_observation[:, None], 3, 1),
        discount=discount,
    )
    metrics = learner.update(lam)
    target = batch.reward - 2.0 * discount.sum(1)
    assert metrics["critic_loss"] == pytest.approx(float(np.mean(target**2)), rel=1e-5)

"""GCSL: relabel (s_t, a_t) with a goal achieved later in the episode, fit by maximum
likelihood; no critic."""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest
import torch

from hindsight.algos.encoder import InputEncoder
from hindsight.algos.gcsl import GCSL, relabeled_targets
from hindsight.algos.learner import LearnerSetup
from hindsight.config import GCSLConfig, TrainConfig, replace
from hindsight.policy import evaluate_run
from hindsight.training.runs import train
from tests.helpers import (
    BOX_INFO,
    exact_match_reward,
    flat,
    plain_her,
    random_batch,
    tagged_storage,
)


def test_the_fitted_rows_carry_goals_achieved_later_in_their_own_episode():
    storage = tagged_storage([6, 3, 5], horizon=6)  # achieved_goal[e, t] = (e, t, 0)
    sampler = plain_her(exact_match_reward)
    batch = sampler.sample(storage, 512, np.random.default_rng(0))
    rows = relabeled_targets(batch)
    assert 0.7 < rows.size / 512 < 0.9
    episode, step = batch.observation[rows, 0], batch.observation[rows, 1]
    assert (batch.goal[rows, 0] == episode).all() and (batch.goal[rows, 1] > step).all()


def test_rows_with_the_original_goal_do_not_move_the_policy(rng):
    torch.manual_seed(0)
    encoder = InputEncoder(BOX_INFO.obs_dim, BOX_INFO.goal_dim)
    learner = GCSL(GCSLConfig(hidden_sizes=(16,)), LearnerSetup(BOX_INFO, encoder))
    twin = copy.deepcopy(learner)
    batch = random_batch(rng, 64)
    batch.relabeled[:] = np.arange(64) % 2 == 0
    other = copy.deepcopy(batch)
    other.action[~batch.relabeled] = -other.action[~batch.relabeled]  # only unfitted rows differ
    metrics = learner.update(batch)
    twin.update(other)
    assert metrics["fitted_rows"] == 32.0
    torch.testing.assert_close(flat(learner.net), flat(twin.net))


def test_box_actions_are_fit_by_mse_toward_the_taken_action(rng):
    torch.manual_seed(0)
    encoder = InputEncoder(BOX_INFO.obs_dim, BOX_INFO.goal_dim)
    learner = GCSL(GCSLConfig(hidden_sizes=(32,)), LearnerSetup(BOX_INFO, encoder))
    batch = random_batch(rng, 64)
    batch.relabeled[:] = True
    unit = np.clip(0.5 * batch.observation[:, :2], -0.9, 0.9)  # a function of the input
    batch = dataclasses.replace(batch, action=BOX_INFO.action_to_env(unit))
    losses = [learner.update(batch)["policy_loss"] for _ in range(200)]
    assert losses[-1] < 0.1 * losses[0]


@pytest.mark.learning
def test_gcsl_solves_five_bits_in_1600_steps(tmp_path):
    config = replace(
        TrainConfig(),
        {
            "env_id": "BitFlipping-v0",
            "env_kwargs": {"n_bits": 5},
            "algo": "gcsl",
            "total_steps": 1600,
            "num_envs": 16,
            "batch_size": 128,
            "cycles_per_epoch": 5,
            "eval_episodes": 16,
            "learner.hidden_sizes": [256],
            "progress": "none",
            "out": str(tmp_path),
        },
    )
    train(config)
    assert evaluate_run(config.out, episodes=100, seed=777).success_rate >= 0.9

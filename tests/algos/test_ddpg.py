"""DDPG: the critic's TD target, the actor's loss, target updates once per cycle, and an
actor that acts the same from a snapshot in another process."""

from __future__ import annotations

import multiprocessing as mp
import pickle
from typing import cast

import numpy as np
import pytest
import torch

from hindsight.algos.ddpg import DDPG
from hindsight.config import DDPGConfig
from tests.helpers import BOX_INFO as INFO
from tests.helpers import constant, flat, make_learner, random_batch


def zero_lr(learner: DDPG) -> DDPG:
    for optim in (learner.actor_optim, learner.critic_optim):
        for group in optim.param_groups:
            group["lr"] = 0.0
    return learner


def test_critic_regresses_on_r_plus_discount_times_the_target_q(rng):
    gamma = 0.5
    batch = random_batch(rng, gamma=gamma)
    batch.reward[:] = -1.0
    batch.discount[:4] = 0.0  # rows whose goal ended: no bootstrap
    for clip, target_q in ((False, -6.0), (True, -6.0)):
        learner = zero_lr(
            make_learner(DDPG, DDPGConfig(hidden_sizes=(8,), clip_target=clip), INFO, gamma)
        )
        constant(learner.critic_target, target_q)
        constant(learner.critic, 0.0)
        expected = np.where(batch.discount > 0, -1.0 + gamma * target_q, -1.0)
        if clip:
            expected = np.clip(expected, -1.0 / (1.0 - gamma), 0.0)
        metrics = learner.update(batch)
        assert metrics["critic_loss"] == pytest.approx(np.mean(expected**2), rel=1e-5)


def test_actor_loss_is_minus_q_plus_the_action_penalty(rng):
    learner = zero_lr(make_learner(DDPG, DDPGConfig(hidden_sizes=(8,), action_l2=2.0), INFO))
    constant(learner.critic, -3.0)
    constant(cast(torch.nn.Sequential, learner.actor), 0.5)  # tanh(0.5) in every action dimension
    metrics = learner.update(random_batch(rng))
    assert metrics["actor_loss"] == pytest.approx(3.0 + 2.0 * np.tanh(0.5) ** 2, rel=1e-5)


def test_targets_move_by_tau_only_when_the_trainer_asks(rng):
    learner = make_learner(DDPG, DDPGConfig(hidden_sizes=(8,), tau=0.25), INFO)
    target_before = flat(learner.critic_target)
    learner.update(random_batch(rng))
    assert torch.equal(target_before, flat(learner.critic_target))
    online = flat(learner.critic)
    learner.targets.update()
    torch.testing.assert_close(flat(learner.critic_target), 0.75 * target_before + 0.25 * online)


def _act_elsewhere(snapshot_bytes: bytes, obs: np.ndarray, goal: np.ndarray, queue) -> None:
    queue.put(pickle.loads(snapshot_bytes).act(obs, goal))


@pytest.mark.slow
def test_a_snapshot_acts_like_the_learner_in_another_process_and_follows_new_weights(rng):
    learner = make_learner(DDPG, DDPGConfig(hidden_sizes=(16,)), INFO)
    learner.encoder.merge(
        learner.encoder.local_stats(rng.normal(size=(50, 3)), rng.normal(size=(50, 2)))
    )
    obs, goal = (
        rng.normal(size=(8, 3)).astype(np.float32),
        rng.normal(size=(8, 2)).astype(np.float32),
    )
    snapshot = learner.policy().snapshot()
    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    proc = ctx.Process(target=_act_elsewhere, args=(pickle.dumps(snapshot), obs, goal, queue))
    proc.start()
    remote = queue.get(timeout=120)
    proc.join(timeout=60)
    np.testing.assert_array_equal(remote, learner.policy().act(obs, goal))
    for _ in range(3):
        learner.update(random_batch(rng))
    assert not np.array_equal(snapshot.act(obs, goal), learner.policy().act(obs, goal))
    snapshot.load_state_dict(learner.policy().state_dict())
    np.testing.assert_array_equal(snapshot.act(obs, goal), learner.policy().act(obs, goal))

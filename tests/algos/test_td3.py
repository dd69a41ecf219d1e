"""TD3: twin critics, target smoothing, delayed actor and target updates, DDPG's options."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from hindsight.algos.exploration import GaussianExploration
from hindsight.algos.factory import build_learner
from hindsight.algos.td3 import TD3
from hindsight.cli import build_parser, config_from_args
from hindsight.config import TD3Config
from hindsight.config.checks import ConfigError
from hindsight.types import GoalEnvInfo
from tests.helpers import BOX_INFO as INFO
from tests.helpers import constant, flat, make_learner, random_batch


def test_actions_lie_in_the_env_range_and_exploration_uses_the_given_rng(rng):
    learner = make_learner(TD3, TD3Config(hidden_sizes=(16,)), INFO)
    actor, noise = learner.policy(), GaussianExploration(0.2, 0.3)
    obs, goal = rng.normal(size=(64, 3)), rng.normal(size=(64, 2))
    for u in (actor.act(obs, goal), noise.select(actor, obs, goal, rng)):
        a = INFO.action_to_env(u)
        assert a.shape == (64, 2) and a.dtype == np.float32
        assert np.all(a >= INFO.action_low) and np.all(a <= INFO.action_high)
    a1 = noise.select(actor, obs, goal, np.random.default_rng(5))
    a2 = noise.select(actor, obs, goal, np.random.default_rng(5))
    np.testing.assert_array_equal(a1, a2)
    np.testing.assert_array_equal(actor.act(obs, goal), actor.act(obs, goal))


def test_actor_and_targets_move_only_every_policy_delay_steps(rng):
    learner = make_learner(TD3, TD3Config(hidden_sizes=(16,), policy_delay=3), INFO)
    actor, actor_t, critic_t = (
        flat(learner.actor),
        flat(learner.actor_target),
        flat(learner.critics_target),
    )
    critics = flat(learner.critics)
    for _ in range(2):
        learner.update(random_batch(rng))
    assert not torch.equal(critics, flat(learner.critics)), "critics learn every step"
    assert torch.equal(actor, flat(learner.actor))
    assert torch.equal(actor_t, flat(learner.actor_target))
    assert torch.equal(critic_t, flat(learner.critics_target))
    learner.update(random_batch(rng))
    assert not torch.equal(actor, flat(learner.actor))
    assert not torch.equal(actor_t, flat(learner.actor_target))
    assert not torch.equal(critic_t, flat(learner.critics_target))
    assert learner.targets is None  # nothing for the trainer to move: they follow update()


def test_critic_target_takes_the_smaller_twin_and_is_clipped(rng):
    gamma = 0.5
    batch = random_batch(rng, gamma=gamma)
    batch.reward[:] = -1.0
    for clip, low_twin, expected in ((False, -5.0, -1.0 + gamma * -5.0), (True, -5.0, -2.0)):
        learner = make_learner(TD3, TD3Config(hidden_sizes=(8,), clip_target=clip), INFO, gamma)
        constant(learner.critics_target[0], -1.0)
        constant(learner.critics_target[1], low_twin)
        constant(learner.critics[0], 0.0)
        constant(learner.critics[1], 0.0)
        metrics = learner.update(batch)
        # Both online critics output 0, so the loss is 2 * target^2: the target is recovered.
        assert metrics["critic_loss"] == pytest.approx(2 * expected**2, rel=1e-5)


def test_state_dict_round_trip_restores_actions_and_step_counter(rng):
    learner = make_learner(TD3, TD3Config(hidden_sizes=(16,)), INFO)
    learner.normalizer.merge(
        learner.normalizer.local_stats(rng.normal(size=(50, 3)), rng.normal(size=(50, 2)))
    )
    for _ in range(3):
        learner.update(random_batch(rng))
    other = make_learner(TD3, TD3Config(hidden_sizes=(16,)), INFO)
    other.load_state_dict(learner.state_dict())
    obs, goal = rng.normal(size=(8, 3)), rng.normal(size=(8, 2))
    np.testing.assert_array_equal(learner.policy().act(obs, goal), other.policy().act(obs, goal))
    assert other.steps == 3


def test_config_cli_and_errors():
    config = config_from_args(
        build_parser().parse_args(["train", "--algo", "td3", "--set", "learner.policy_delay=4"])
    )
    assert config.algo == "td3" and config.learner == TD3Config(policy_delay=4)
    assert isinstance(build_learner(config, INFO), TD3)
    with pytest.raises(ConfigError, match="learner.policy_delay"):
        TD3Config(policy_delay=0)
    discrete = GoalEnvInfo(3, 2, 1, 10, np.zeros(1, np.float32), np.ones(1, np.float32), 2)
    with pytest.raises(ValueError, match="--algo dqn"):
        make_learner(TD3, TD3Config(), discrete)

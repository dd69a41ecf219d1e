"""TD3: twin critics, target smoothing, delayed actor and target updates, DDPG's options."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from hindsight.algos import TD3
from hindsight.algos.common import target_bounds
from hindsight.cli import build_parser, config_from_args
from hindsight.config import ConfigError, TD3Config
from hindsight.envs import GoalEnvInfo
from hindsight.replay import TransitionBatch
from hindsight.train import build_learner

INFO = GoalEnvInfo(
    obs_dim=3,
    goal_dim=2,
    action_dim=2,
    horizon=10,
    action_low=np.array([-2.0, 0.0], np.float32),
    action_high=np.array([2.0, 1.0], np.float32),
    discrete_actions=None,
)


def random_batch(rng: np.random.Generator, n: int = 32) -> TransitionBatch:
    return TransitionBatch(
        observation=rng.normal(size=(n, 3)).astype(np.float32),
        goal=rng.normal(size=(n, 2)).astype(np.float32),
        action=rng.uniform(INFO.action_low, INFO.action_high, (n, 2)).astype(np.float32),
        reward=-(rng.random(n) < 0.5).astype(np.float32),
        next_observation=rng.normal(size=(n, 3)).astype(np.float32),
        terminated=np.zeros(n, np.bool_),
        relabeled=np.zeros(n, np.bool_),
    )


def flat(module: torch.nn.Module) -> torch.Tensor:
    return torch.cat([p.detach().flatten() for p in module.parameters()]).clone()


def constant(module: torch.nn.Sequential, value: float) -> None:
    """Make an MLP output `value` everywhere (last layer zero weights, bias value)."""
    with torch.no_grad():
        module[-1].weight.zero_()
        module[-1].bias.fill_(value)


def test_actions_lie_in_the_env_range_and_exploration_uses_the_given_rng(rng):
    learner = TD3(TD3Config(hidden_sizes=(16,)), INFO, gamma=0.9)
    obs, goal = rng.normal(size=(64, 3)), rng.normal(size=(64, 2))
    for explore in (False, True):
        a = learner.act(obs, goal, explore, rng)
        assert a.shape == (64, 2) and a.dtype == np.float32
        assert np.all(a >= INFO.action_low) and np.all(a <= INFO.action_high)
    a1 = learner.act(obs, goal, True, np.random.default_rng(5))
    a2 = learner.act(obs, goal, True, np.random.default_rng(5))
    np.testing.assert_array_equal(a1, a2)
    greedy = learner.act(obs, goal, False, rng)
    np.testing.assert_array_equal(greedy, learner.act(obs, goal, False, np.random.default_rng(9)))


def test_actor_and_targets_move_only_every_policy_delay_steps(rng):
    learner = TD3(TD3Config(hidden_sizes=(16,), policy_delay=3), INFO, gamma=0.9)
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
    # The trainer's per-cycle call leaves the targets alone (they follow update()).
    before = flat(learner.critics_target)
    learner.update_targets()
    assert torch.equal(before, flat(learner.critics_target))


def test_critic_target_takes_the_smaller_twin_and_is_clipped(rng):
    gamma = 0.5
    batch = random_batch(rng)
    batch.reward[:] = -1.0
    for clip, low_twin, expected in ((False, -5.0, -1.0 + gamma * -5.0), (True, -5.0, -2.0)):
        bounds = target_bounds((-1.0, 0.0), gamma) if clip else None
        learner = TD3(TD3Config(hidden_sizes=(8,)), INFO, gamma, target_bounds=bounds)
        constant(learner.critics_target[0], -1.0)
        constant(learner.critics_target[1], low_twin)
        constant(learner.critics[0], 0.0)
        constant(learner.critics[1], 0.0)
        metrics = learner.update(batch)
        # Both online critics output 0, so the loss is 2 * target^2: the target is recovered.
        assert metrics["critic_loss"] == pytest.approx(2 * expected**2, rel=1e-5)


def test_state_dict_round_trip_restores_actions_and_step_counter(rng):
    learner = TD3(TD3Config(hidden_sizes=(16,)), INFO, gamma=0.9)
    learner.normalizer.merge(
        learner.normalizer.local_stats(rng.normal(size=(50, 3)), rng.normal(size=(50, 2)))
    )
    for _ in range(3):
        learner.update(random_batch(rng))
    other = TD3(TD3Config(hidden_sizes=(16,)), INFO, gamma=0.9)
    other.load_state_dict(learner.state_dict())
    obs, goal = rng.normal(size=(8, 3)), rng.normal(size=(8, 2))
    np.testing.assert_array_equal(
        learner.act(obs, goal, False, rng), other.act(obs, goal, False, rng)
    )
    assert other.steps == 3


def test_config_cli_and_errors():
    config = config_from_args(
        build_parser().parse_args(["train", "--algo", "td3", "--set", "td3.policy_delay=4"])
    )
    assert config.algo == "td3" and config.td3.policy_delay == 4
    assert isinstance(build_learner(config, INFO), TD3)
    with pytest.raises(ConfigError, match="td3.policy_delay"):
        TD3Config(policy_delay=0)
    discrete = GoalEnvInfo(3, 2, 1, 10, np.zeros(1, np.float32), np.ones(1, np.float32), 2)
    with pytest.raises(ValueError, match="--algo dqn"):
        TD3(TD3Config(), discrete, 0.9)

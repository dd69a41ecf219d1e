"""SAC: squashed Gaussian log-probs, twin soft targets, automatic temperature, DDPG's options."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from hindsight.algos.exploration import PolicySampling
from hindsight.algos.factory import build_learner
from hindsight.algos.sac import SAC, squashed_sample
from hindsight.cli import build_parser, config_from_args
from hindsight.config import SACConfig
from hindsight.config.checks import ConfigError
from tests.helpers import BOX_INFO as INFO
from tests.helpers import constant, flat, make_learner, random_batch


def test_squashed_log_prob_matches_torch_tanh_normal():
    torch.manual_seed(0)
    mean, log_std = torch.randn(256, 3) * 2, torch.randn(256, 3) * 0.5
    u, logp = squashed_sample(mean, log_std)
    reference = torch.distributions.TransformedDistribution(
        torch.distributions.Normal(mean, log_std.exp()),
        [torch.distributions.transforms.TanhTransform()],
    )
    inner = torch.atanh(u.clamp(-1 + 1e-6, 1 - 1e-6))
    ok = inner.abs().max(-1).values < 5  # where atanh is still accurate in float32
    expected = reference.log_prob(torch.tanh(inner)).sum(-1, keepdim=True)
    torch.testing.assert_close(logp[ok], expected[ok], rtol=1e-3, atol=1e-3)
    _, logp0 = squashed_sample(torch.zeros(1, 4), torch.zeros(1, 4), deterministic=True)
    assert logp0.item() == pytest.approx(-2 * math.log(2 * math.pi))


def test_evaluation_acts_with_the_mean_and_exploration_samples_from_rng(rng):
    actor = make_learner(SAC, SACConfig(hidden_sizes=(16,)), INFO).policy()
    sampling = PolicySampling()
    obs, goal = rng.normal(size=(64, 3)), rng.normal(size=(64, 2))
    greedy = actor.act(obs, goal)
    np.testing.assert_array_equal(greedy, actor.act(obs, goal))
    a1 = sampling.select(actor, obs, goal, np.random.default_rng(3))
    np.testing.assert_array_equal(a1, sampling.select(actor, obs, goal, np.random.default_rng(3)))
    assert not np.allclose(a1, greedy)
    for u in (greedy, a1):
        a = INFO.action_to_env(u)
        assert np.all(a >= INFO.action_low) and np.all(a <= INFO.action_high)


@pytest.mark.parametrize(("target_entropy", "rises"), [(50.0, True), (-50.0, False)])
def test_temperature_rises_when_entropy_is_below_target(rng, target_entropy, rises):
    learner = make_learner(SAC, SACConfig(hidden_sizes=(16,), target_entropy=target_entropy), INFO)
    before = learner.alpha
    metrics = learner.update(random_batch(rng))
    assert (learner.alpha > before) == rises
    assert metrics["alpha"] == pytest.approx(learner.alpha)


def test_soft_target_uses_the_smaller_twin_and_clipping(rng):
    gamma = 0.5
    batch = random_batch(rng, gamma=gamma)
    batch.reward[:] = -1.0
    # alpha tiny: the entropy term vanishes and the target is r + gamma * min(Q1', Q2').
    for clip, expected in ((False, -1.0 + gamma * -5.0), (True, -2.0)):
        config = SACConfig(hidden_sizes=(8,), clip_target=clip, init_alpha=1e-8)
        learner = make_learner(SAC, config, INFO, gamma)
        constant(learner.critics_target[0], -1.0)
        constant(learner.critics_target[1], -5.0)
        constant(learner.critics[0], 0.0)
        constant(learner.critics[1], 0.0)
        assert learner.update(batch)["critic_loss"] == pytest.approx(2 * expected**2, rel=1e-4)


def test_targets_follow_each_step_and_state_round_trips(rng):
    learner = make_learner(SAC, SACConfig(hidden_sizes=(16,)), INFO)
    target = flat(learner.critics_target)
    learner.update(random_batch(rng))
    assert not torch.equal(target, flat(learner.critics_target))
    assert learner.targets is None  # nothing for the trainer to move: they follow update()
    learner.normalizer.merge(
        learner.normalizer.local_stats(rng.normal(size=(9, 3)), rng.normal(size=(9, 2)))
    )
    other = make_learner(SAC, SACConfig(hidden_sizes=(16,)), INFO)
    other.load_state_dict(learner.state_dict())
    obs, goal = rng.normal(size=(8, 3)), rng.normal(size=(8, 2))
    np.testing.assert_array_equal(learner.policy().act(obs, goal), other.policy().act(obs, goal))
    assert other.alpha == learner.alpha


def test_config_cli_and_errors():
    config = config_from_args(
        build_parser().parse_args(["train", "--algo", "sac", "--set", "learner.init_alpha=0.2"])
    )
    assert config.algo == "sac" and config.learner == SACConfig(init_alpha=0.2)
    assert isinstance(build_learner(config, INFO), SAC)
    with pytest.raises(ConfigError, match="learner.init_alpha"):
        SACConfig(init_alpha=0.0)
    with pytest.raises(ConfigError, match="log_std_bounds"):
        SACConfig(log_std_bounds=(2.0, -2.0))

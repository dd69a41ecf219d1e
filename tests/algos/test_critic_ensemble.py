"""DDPG's critic ensemble (learner.critics > 1): each member is an MLP critic, the TD target
is the min over a random subset of the target critics, the actor climbs the members' mean, the
target stays in the reachable return range, and one critic is DDPG as it always was."""

from __future__ import annotations

import dataclasses
import math
from collections import Counter
from typing import Any

import numpy as np
import pytest
import torch

from hindsight.algos.common import mlp
from hindsight.algos.ddpg import DDPG
from hindsight.algos.ensemble import CriticEnsemble
from hindsight.config import DDPGConfig, TrainConfig, replace
from hindsight.config.checks import ConfigError
from hindsight.runio.checkpoint import load_checkpoint
from hindsight.training.runs import resume, train
from tests.helpers import BOX_INFO as INFO
from tests.helpers import make_learner, random_batch

GAMMA = 0.9


def ensemble_learner(critics: int, subset: int = 2, **fields: Any) -> DDPG:
    """A DDPG of `critics` critics that learns nothing (zero learning rates): each update
    shows its losses for fixed networks."""
    config = DDPGConfig(hidden_sizes=(8, 8), critics=critics, critic_subset=subset, **fields)
    learner = make_learner(DDPG, config, INFO, GAMMA)
    for optim in (learner.actor_optim, learner.critic_optim):
        for group in optim.param_groups:
            group["lr"] = 0.0
    return learner


def constant_members(ensemble: torch.nn.Module, values: list[float]) -> None:
    """Member i outputs values[i] everywhere (last layer: zero weights, bias values[i])."""
    assert isinstance(ensemble, CriticEnsemble)
    with torch.no_grad():
        ensemble.weights[-1].zero_()
        ensemble.biases[-1].copy_(torch.tensor(values).view(-1, 1, 1))


def rewarded_batch(rng: np.random.Generator) -> Any:
    """Rows all rewarded -1, none terminal: each target is -1 + GAMMA * Q'(s', a')."""
    batch = random_batch(rng, gamma=GAMMA)
    batch.reward[:] = -1.0
    return batch


def target_of(learner: DDPG, rng: np.random.Generator) -> float:
    """The one TD target of an update whose online critics all output 0: each member's loss
    is target^2, and the members' losses add up."""
    loss = learner.update(rewarded_batch(rng))["critic_loss"]
    return -math.sqrt(loss / learner.config.critics)


@pytest.mark.parametrize("layer_norm", [False, True])
def test_each_member_computes_what_an_mlp_critic_with_its_weights_computes(layer_norm):
    torch.manual_seed(0)
    ensemble = CriticEnsemble(3, 5, (8, 8), 2, layer_norm)
    with torch.no_grad():
        for scale in ensemble.norm_scales:
            scale.uniform_(0.5, 1.5)  # members with LayerNorm weights of their own
    x = torch.randn(16, 5)
    q = ensemble(x)
    assert q.shape == (3, 16, 2)
    for i in range(3):
        single = mlp(5, (8, 8), 2, layer_norm)
        linears = [m for m in single if isinstance(m, torch.nn.Linear)]
        norms = [m for m in single if isinstance(m, torch.nn.LayerNorm)]
        with torch.no_grad():
            for layer, weight, bias in zip(linears, ensemble.weights, ensemble.biases, strict=True):
                layer.weight.copy_(weight[i].T)
                layer.bias.copy_(bias[i, 0])
            for norm, scale, shift in zip(
                norms, ensemble.norm_scales, ensemble.norm_shifts, strict=True
            ):
                norm.weight.copy_(scale[i, 0])
                norm.bias.copy_(shift[i, 0])
        torch.testing.assert_close(q[i], single(x))


def test_the_target_is_the_min_over_a_random_pair_of_the_target_critics(rng):
    """Members worth -1, -2, -3, -4: the lowest is in half of the 6 pairs, so it sets the
    target half of the time; -3 in 2 pairs of 6 without it, -2 in one, -1 never."""
    torch.manual_seed(0)
    learner = ensemble_learner(4, subset=2)
    constant_members(learner.critic, [0.0] * 4)
    constant_members(learner.critic_target, [-1.0, -2.0, -3.0, -4.0])
    draws = 600
    seen = Counter(round((target_of(learner, rng) + 1.0) / GAMMA) for _ in range(draws))
    assert set(seen) <= {-2, -3, -4}
    for value, share in ((-4, 1 / 2), (-3, 1 / 3), (-2, 1 / 6)):
        assert seen[value] / draws == pytest.approx(share, abs=0.06), seen


def test_a_subset_of_every_critic_takes_the_min_over_all_of_them(rng):
    learner = ensemble_learner(3, subset=3)
    constant_members(learner.critic, [0.0] * 3)
    constant_members(learner.critic_target, [-2.0, -1.0, -3.0])
    for _ in range(5):
        assert target_of(learner, rng) == pytest.approx(-1.0 + GAMMA * -3.0, rel=1e-5)


def test_only_the_drawn_target_critics_run():
    torch.manual_seed(0)
    ensemble = CriticEnsemble(5, 4, (8,), 1)
    x = torch.randn(6, 4)
    drawn = torch.tensor([3, 1])
    torch.testing.assert_close(ensemble(x, drawn), ensemble(x)[drawn])


def test_every_member_regresses_on_the_one_target(rng):
    """Online members at 0 and -1 against a target of -1 + 0.9 * -2 = -2.8: the loss is the
    sum of the members' own squared errors."""
    learner = ensemble_learner(2)
    constant_members(learner.critic, [0.0, -1.0])
    constant_members(learner.critic_target, [-2.0, -2.0])
    loss = learner.update(rewarded_batch(rng))["critic_loss"]
    assert loss == pytest.approx(2.8**2 + 1.8**2, rel=1e-5)


def test_prioritised_replay_weights_each_member_and_keeps_their_mean_td_error(rng):
    """Members at 0 and -1 against the target -2.8, rows weighted w: the loss is
    mean(w 2.8^2) + mean(w 1.8^2), and each row's |TD error| is the members' mean 2.3."""
    learner = ensemble_learner(2)
    constant_members(learner.critic, [0.0, -1.0])
    constant_members(learner.critic_target, [-2.0, -2.0])
    batch = rewarded_batch(rng)
    weight = np.linspace(0.5, 1.5, len(batch.reward)).astype(np.float32)
    loss = learner.update(dataclasses.replace(batch, weight=weight))["critic_loss"]
    assert loss == pytest.approx(np.mean(weight) * (2.8**2 + 1.8**2), rel=1e-5)
    np.testing.assert_allclose(learner.td_errors(), np.full(len(weight), 2.3), rtol=1e-5)


def test_the_actor_climbs_the_mean_of_the_ensemble_not_its_min(rng):
    learner = ensemble_learner(4, action_l2=0.0)
    constant_members(learner.critic, [-1.0, -2.0, -3.0, -6.0])
    assert learner.update(random_batch(rng))["actor_loss"] == pytest.approx(3.0, rel=1e-5)


@pytest.mark.parametrize(("value", "target"), [(5.0, 0.0), (-100.0, -1.0 / (1.0 - GAMMA))])
def test_targets_stay_inside_the_reachable_return_range(rng, value, target):
    """Rewards in [-1, 0]: returns lie in [-1/(1-gamma), 0], whatever the target critics say."""
    learner = ensemble_learner(3, clip_target=True)
    constant_members(learner.critic, [0.0] * 3)
    constant_members(learner.critic_target, [value] * 3)
    loss = learner.update(rewarded_batch(rng))["critic_loss"]
    assert loss == pytest.approx(3 * target**2, rel=1e-5, abs=1e-12)


def test_one_critic_is_ddpg_as_before_and_draws_nothing(rng):
    """critics 1: the plain MLP critic (its weights save under the same names), critic_subset
    unused, and no draw from torch's generator, so a run's random stream is unchanged."""
    batch = random_batch(rng)
    metrics = []
    for subset in (2, 5):
        torch.manual_seed(0)
        learner = make_learner(DDPG, DDPGConfig(hidden_sizes=(8,), critic_subset=subset), INFO)
        assert isinstance(learner.critic, torch.nn.Sequential)
        assert list(learner.critic.state_dict()) == ["0.weight", "0.bias", "2.weight", "2.bias"]
        state = torch.get_rng_state()
        metrics.append([learner.update(batch) for _ in range(3)])
        assert torch.equal(state, torch.get_rng_state())
    assert metrics[0] == metrics[1]


def test_a_subset_larger_than_the_ensemble_is_refused_with_the_fix():
    with pytest.raises(ConfigError, match="critic_subset 4 is more than the 3 critics"):
        DDPGConfig(critics=3, critic_subset=4)
    assert DDPGConfig(critics=1, critic_subset=2).critics == 1  # unused with one critic
    with pytest.raises(ConfigError, match="critics"):
        DDPGConfig(critics=0)


TINY: dict[str, Any] = dict(
    env_id="FetchReach-v4",
    algo="ddpg",
    seed=5,
    num_envs=2,
    cycles_per_epoch=2,
    updates_per_cycle=5,
    eval_episodes=2,
    save_storage=True,
    progress="none",
    torch_threads=1,
)


@pytest.mark.slow
def test_a_run_with_three_critics_resumes_bit_for_bit(tmp_path):
    """The ensemble's weights, its target and Adam state save and load, and the draws of the
    target subsets continue from the checkpoint's random state."""
    ensemble = replace(TrainConfig(**TINY), {"learner.critics": 3, "learner.layer_norm": True})
    train(replace(ensemble, {"total_steps": 600, "out": str(tmp_path / "a")}))
    train(replace(ensemble, {"total_steps": 400, "out": str(tmp_path / "b")}))
    resume(tmp_path / "b", {"total_steps": 600})
    whole, resumed = load_checkpoint(tmp_path / "a"), load_checkpoint(tmp_path / "b")
    assert resumed["learner"]["critic"]["weights.0"].shape[0] == 3
    for part in ("actor", "critic", "actor_target", "critic_target"):
        for key, value in whole["learner"][part].items():
            assert torch.equal(value, resumed["learner"][part][key]), (part, key)

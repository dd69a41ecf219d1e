"""NoisyLinear (factorised Gaussian, Fortunato et al.) with one stored noise head per env."""

from __future__ import annotations

from typing import cast

import numpy as np
import torch
import torch.nn.functional as F

from hindsight.algos.actors import NoisyTanhActor
from hindsight.algos.ddpg import DDPG
from hindsight.algos.exploration import NoisyHeads
from hindsight.algos.factory import build_learner
from hindsight.algos.noisy import NoisyLinear, NoisyMLP, scaled
from hindsight.config import TrainConfig, replace
from tests.helpers import BOX_INFO, random_batch


def test_head_noise_has_one_factorised_row_per_head():
    layer = NoisyLinear(5, 3, heads=4, sigma0=0.5)
    assert layer.eps_in.shape == (4, 5) and layer.eps_out.shape == (4, 3)
    layer.renoise(np.ones(4, np.bool_), np.random.default_rng(0))
    x = torch.randn(4, 5)
    heads = torch.arange(4)
    # factorised: head h's weight noise is the outer product f(eps_out) f(eps_in)^T
    for h in range(4):
        w = layer.weight_mu + layer.weight_sigma * torch.outer(layer.eps_out[h], layer.eps_in[h])
        b = layer.bias_mu + layer.bias_sigma * layer.eps_out[h]
        torch.testing.assert_close(layer.forward_heads(x, heads)[h], F.linear(x[h], w, b))


def test_scaled_noise_is_sign_times_root():
    torch.testing.assert_close(scaled(torch.tensor([-4.0, 0.0, 9.0])), torch.tensor([-2.0, 0, 3]))


def test_noise_off_is_deterministic_and_equals_the_mean_weights():
    net = NoisyMLP(4, (8,), 2, heads=3, sigma0=0.5)
    net.renoise(np.ones(3, np.bool_), np.random.default_rng(0), None)
    x = torch.randn(6, 4)
    net.eval()
    a, b = net(x), net(x)
    torch.testing.assert_close(a, b)
    torch.testing.assert_close(a, net.noise_free(x))
    first, last = net.noisy[0], net.noisy[1]
    expected = F.linear(F.relu(F.linear(x, first.weight_mu, first.bias_mu)), last.weight_mu)
    torch.testing.assert_close(a, expected + last.bias_mu)
    net.train()
    assert not torch.allclose(net(x), net(x))  # training draws fresh noise per call


def test_heads_differ_and_partial_renoise_touches_one_layer_of_the_masked_heads():
    net = NoisyMLP(4, (8, 8), 2, heads=3, sigma0=0.5)
    rng = np.random.default_rng(0)
    net.renoise(np.ones(3, np.bool_), rng, None)
    x = torch.randn(1, 4).repeat(3, 1)
    out = net.forward_heads(x, torch.arange(3))
    assert not torch.allclose(out[0], out[1])
    before = [(m.eps_in.clone(), m.eps_out.clone()) for m in net.noisy]
    net.renoise(np.array([False, True, False]), rng, layer=1)
    for i, (m, (eps_in, eps_out)) in enumerate(zip(net.noisy, before, strict=True)):
        changed = (m.eps_in != eps_in).any(-1) | (m.eps_out != eps_out).any(-1)
        assert changed.tolist() == ([False, True, False] if i == 1 else [False] * 3)


def test_noisy_heads_draw_everything_first_then_one_layer_per_episode_start():
    torch.manual_seed(0)
    config = replace(TrainConfig(algo="ddpg"), {"exploration.kind": "noisy", "num_envs": 2})
    learner = build_learner(replace(config, {"learner.hidden_sizes": [8, 8]}), BOX_INFO)
    actor = learner.policy()
    assert isinstance(actor, NoisyTanhActor)
    explore, rng = NoisyHeads("one_layer"), np.random.default_rng(0)
    obs, goal = np.zeros((2, BOX_INFO.obs_dim)), np.zeros((2, BOX_INFO.goal_dim))
    explore.reset(np.ones(2, np.bool_))
    noisy = explore.select(actor, obs, goal, rng)
    assert all((m.eps_in != 0).all() for m in actor.net.noisy)
    assert not np.allclose(noisy[0], noisy[1])  # same input, different heads
    np.testing.assert_array_equal(actor.act(obs, goal)[0], actor.act(obs, goal)[1])
    layers = [m.eps_in.clone() for m in actor.net.noisy]
    explore.reset(np.array([True, False]))
    explore.select(actor, obs, goal, rng)
    changed = [
        bool((m.eps_in != old).any()) for m, old in zip(actor.net.noisy, layers, strict=True)
    ]
    assert changed == [True, False, False]


def test_ddpg_with_a_noisy_actor_trains_sigma_and_keeps_its_target_noise_free():
    torch.manual_seed(0)
    config = replace(
        TrainConfig(algo="ddpg"), {"exploration.kind": "noisy", "learner.hidden_sizes": [16]}
    )
    learner = cast(DDPG, build_learner(config, BOX_INFO))
    actor_net = cast(NoisyMLP, learner.actor)  # exploration.kind=noisy
    assert not learner.actor_target.training
    x = torch.randn(5, learner.encoder.out_dim)
    torch.testing.assert_close(learner.actor_target(x), learner.actor_target(x))
    sigma = actor_net.noisy[0].weight_sigma.detach().clone()
    learner.update(random_batch(np.random.default_rng(0), 32))
    assert not torch.equal(sigma, actor_net.noisy[0].weight_sigma)

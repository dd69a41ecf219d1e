"""PPO: GAE by hand (a termination and a truncation), the clipped surrogate by hand, the
tanh-Gaussian policy, and one learn call over a rollout."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from hindsight.algos.encoder import InputEncoder
from hindsight.algos.factory import replay_learner
from hindsight.algos.learner import LearnerSetup
from hindsight.algos.ppo import PPO, GaussianPolicy, clipped_surrogate, gae
from hindsight.config import PPOConfig
from hindsight.types import EpisodeBatch
from tests.helpers import BOX_INFO as INFO


def test_gae_matches_a_hand_computation_with_a_termination_and_a_truncation():
    gamma, lam = 0.5, 0.5
    # Episode 0 terminates at its last step t = 2: no bootstrap from V(s_3) = 10.
    # Episode 1 is truncated after 2 steps (a time limit): it bootstraps from V(s_2) = 4, and
    # its padding step t = 2 (reward 99) is never read.
    reward = np.array([[-1.0, -1.0, 0.0], [-1.0, 0.0, 99.0]])
    value = np.array([[1.0, 2.0, 3.0], [1.0, 1.0, 50.0]])
    next_value = np.array([[2.0, 3.0, 10.0], [1.0, 4.0, 60.0]])
    terminated = np.array([[False, False, True], [False, False, False]])
    length = np.array([3, 2])
    # Episode 0: delta = (-1 + .5*2 - 1, -1 + .5*3 - 2, 0 - 3) = (-1, -1.5, -3);
    #   A_2 = -3, A_1 = -1.5 + .25 * -3 = -2.25, A_0 = -1 + .25 * -2.25 = -1.5625.
    # Episode 1: delta_1 = 0 + .5*4 - 1 = 1 = A_1 (the recursion stops at the time limit);
    #   delta_0 = -1 + .5*1 - 1 = -1.5, A_0 = -1.5 + .25 * 1 = -1.25; A_2 = 0 (padding).
    expected = np.array([[-1.5625, -2.25, -3.0], [-1.25, 1.0, 0.0]])
    advantage = gae(reward, value, next_value, terminated, length, gamma, lam)
    np.testing.assert_allclose(advantage, expected, rtol=1e-6)


def test_gae_with_lambda_0_is_the_td_error_and_with_lambda_1_the_monte_carlo_advantage():
    rng = np.random.default_rng(0)
    reward, value = -rng.random((1, 4)), rng.random((1, 4))
    next_value = np.append(value[:, 1:], [[0.0]], axis=1)
    terminated = np.array([[False, False, False, True]])
    length = np.array([4])
    td = reward + 0.9 * next_value * ~terminated - value
    np.testing.assert_allclose(gae(reward, value, next_value, terminated, length, 0.9, 0.0), td)
    returns = [sum(0.9**k * reward[0, t + k] for k in range(4 - t)) for t in range(4)]
    mc = gae(reward, value, next_value, terminated, length, 0.9, 1.0)
    np.testing.assert_allclose(mc[0], np.array(returns) - value[0], rtol=1e-6)


def test_clipped_surrogate_matches_a_hand_example_and_stops_gradients_outside_the_clip():
    ratio = torch.tensor([1.5, 0.5, 1.1, 0.7])
    advantage = torch.tensor([1.0, 1.0, -1.0, -1.0])
    log_prob = torch.log(ratio).requires_grad_()
    loss = clipped_surrogate(log_prob, torch.zeros(4), advantage, clip=0.2)
    # min(rho A, clip(rho) A) per row: min(1.5, 1.2), min(0.5, 0.8), min(-1.1, -1.1),
    # min(-0.7, -0.8) = 1.2, 0.5, -1.1, -0.8; the loss is minus their mean.
    assert loss.item() == pytest.approx(-(1.2 + 0.5 - 1.1 - 0.8) / 4)
    loss.backward()
    assert log_prob.grad is not None
    moved = log_prob.grad.abs() > 0
    # Row 0 gained beyond 1 + eps with A > 0, row 3 lost beyond 1 - eps with A < 0: clipped.
    assert moved.tolist() == [False, True, True, False]


def test_policy_log_prob_and_entropy_are_the_gaussians():
    net = GaussianPolicy(3, (8,), 2, log_std=-0.5)
    inputs, x = torch.randn(5, 3), torch.randn(5, 2)
    normal = torch.distributions.Normal(net(inputs), torch.full((2,), -0.5).exp())
    torch.testing.assert_close(net.log_prob(inputs, x), normal.log_prob(x).sum(-1))
    torch.testing.assert_close(net.entropy(), normal.entropy()[0].sum())


def make_ppo(**fields) -> PPO:
    config = PPOConfig(hidden_sizes=(16,), **fields)
    encoder = InputEncoder(INFO.obs_dim, INFO.goal_dim)
    return PPO(config, LearnerSetup(INFO, encoder, (-10.0, 0.0)), gamma=0.9)


def test_evaluation_takes_tanh_of_the_mean_and_exploration_samples_from_rng(rng):
    ppo = make_ppo(init_log_std=-1.0)
    actor = ppo.policy()
    obs, goal = rng.normal(size=(4, 3)), rng.normal(size=(4, 2))
    with torch.no_grad():
        mean = ppo.net(ppo.encoder.encode(obs, goal)).numpy()
    np.testing.assert_allclose(actor.act(obs, goal), np.tanh(mean), rtol=1e-6)
    a = actor.sample(obs, goal, np.random.default_rng(3))
    np.testing.assert_array_equal(a, actor.sample(obs, goal, np.random.default_rng(3)))
    assert np.all(np.abs(a) < 1.0) and not np.allclose(a, np.tanh(mean))


def rollout(rng: np.random.Generator, ppo: PPO, E: int = 4, T: int = 6) -> EpisodeBatch:
    obs = rng.normal(size=(E, T + 1, 3)).astype(np.float32)
    goal = rng.normal(size=(E, T, 2)).astype(np.float32)
    u = ppo.policy().sample(obs[:, :-1].reshape(E * T, 3), goal.reshape(E * T, 2), rng)
    return EpisodeBatch(
        observation=obs,
        achieved_goal=obs[..., :2].copy(),
        desired_goal=goal,
        action=INFO.action_to_env(u).reshape(E, T, 2),
        success=np.zeros((E, T), np.float32),
        terminated=np.zeros((E, T), np.bool_),
        length=np.array([T, T, 3, 1]),
    )


def test_learn_starts_at_ratio_one_and_raises_the_likelihood_of_advantaged_actions(rng):
    """Rewards 0 for actions whose first dimension is above the range's middle, -1 else: after
    one learn call those actions are likelier, and the first step saw pi = pi_old."""
    ppo = make_ppo(epochs=1, minibatch_size=1000, lr=1e-2)
    episodes = rollout(rng, ppo)
    reward = np.where(episodes.action[..., 0] > 0.0, 0.0, -1.0).astype(np.float32)
    inputs = ppo.encoder.encode(
        episodes.observation[:, :-1].reshape(-1, 3), episodes.desired_goal.reshape(-1, 2)
    )

    def mean_first_dim() -> float:
        with torch.no_grad():
            return float(torch.tanh(ppo.net(inputs))[:, 0].mean())

    before = mean_first_dim()
    metrics = ppo.learn(episodes, reward, rng)
    assert metrics["ppo_approx_kl"] == pytest.approx(0.0, abs=1e-6)  # one step: ratio 1
    assert metrics["ppo_rollout_steps"] == 6 + 6 + 3 + 1  # padding rows are not trained on
    for _ in range(20):
        ppo.learn(episodes, reward, rng)
    assert mean_first_dim() > before + 0.2


def test_ppo_offers_no_replay_update_and_round_trips_its_state(rng):
    ppo = make_ppo()
    assert ppo.kind == "on_policy" and not hasattr(ppo, "update")  # it learns by `learn`
    with pytest.raises(TypeError, match="learns from its own rounds, not from replay"):
        replay_learner(ppo)  # what an off-policy schedule would ask of it
    other = make_ppo()
    other.load_state_dict(ppo.state_dict())
    obs, goal = rng.normal(size=(2, 3)), rng.normal(size=(2, 2))
    np.testing.assert_array_equal(other.policy().act(obs, goal), ppo.policy().act(obs, goal))


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("clip_range", 0.0, "learner.clip_range must be in \\(0, 1\\)"),
        ("gae_lambda", 1.5, "learner.gae_lambda must be in \\[0, 1\\]"),
        ("epochs", 0, "learner.epochs must be >= 1"),
        ("ent_coef", -0.1, "learner.ent_coef must be >= 0"),
        ("hidden_sizes", (0,), "learner.hidden_sizes must be positive layer widths"),
    ],
)
def test_bad_ppo_values_are_refused_naming_the_field(field, value, message):
    with pytest.raises(ValueError, match=message):
        PPOConfig(**{field: value})

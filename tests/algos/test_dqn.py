"""Double DQN: targets, losses, clipping, exploration schedule, config and CLI wiring."""

from __future__ import annotations

import json
from typing import cast

import numpy as np
import pytest
import torch
from torch import nn

from hindsight.algos.dqn import DQN
from hindsight.algos.exploration import EpsilonGreedy
from hindsight.cli import main
from hindsight.config import DQNConfig, TrainConfig, replace
from hindsight.config.checks import ConfigError
from hindsight.types import GoalEnvInfo
from tests.helpers import make_learner, with_discount

GAMMA = 0.9


def discrete_info(n: int = 3, dim: int = 2) -> GoalEnvInfo:
    return GoalEnvInfo(
        obs_dim=dim,
        goal_dim=dim,
        action_dim=1,
        horizon=10,
        action_low=np.zeros(1, np.float32),
        action_high=np.full(1, n - 1, np.float32),
        discrete_actions=n,
    )


def set_constant(net: nn.Sequential, values: list[float]) -> None:
    """Make a one-layer Q network ignore its input and return `values` for every row."""
    last = cast(nn.Linear, net[-1])
    with torch.no_grad():
        last.weight.zero_()
        last.bias.copy_(torch.tensor(values))


def learner_with(online: list[float], target: list[float], **cfg) -> DQN:
    dqn = make_learner(DQN, DQNConfig(hidden_sizes=(), **cfg), discrete_info(), GAMMA)
    set_constant(dqn.q, online)
    set_constant(dqn.q_target, target)
    dqn.optim = torch.optim.SGD(dqn.q.parameters(), lr=0.0)
    return dqn


def one_transition(reward: float = -1.0, terminated: bool = False, action: int = 0):
    return with_discount(
        dict(
            observation=np.zeros((1, 2), np.float32),
            goal=np.zeros((1, 2), np.float32),
            action=np.array([[action]], np.float32),
            reward=np.array([reward], np.float32),
            next_observation=np.zeros((1, 2), np.float32),
            terminated=np.array([terminated]),
            relabeled=np.array([False]),
        ),
        GAMMA,
    )


def test_double_dqn_values_the_online_argmax_with_the_target_net():
    # online argmax is action 1; the target net alone would pick action 2 (value -1).
    online, target = [0.0, 1.0, 0.0], [-5.0, -2.0, -1.0]
    double = learner_with(online, target).update(one_transition())
    plain = learner_with(online, target, double=False).update(one_transition())
    assert double["q_loss"] == pytest.approx((-1.0 + GAMMA * -2.0) ** 2)
    assert plain["q_loss"] == pytest.approx((-1.0 + GAMMA * -1.0) ** 2)
    assert double["q_mean"] == pytest.approx(0.0)  # Q of the stored action 0


def test_terminal_transitions_do_not_bootstrap():
    metrics = learner_with([0.0, 0.0, 0.0], [-3.0, -3.0, -3.0]).update(
        one_transition(reward=0.0, terminated=True, action=2)
    )
    assert metrics["q_loss"] == pytest.approx(0.0)


def test_target_is_clipped_to_the_range_of_sparse_returns():
    low = -1.0 / (1.0 - GAMMA)
    clipped = learner_with([0.0] * 3, [-100.0] * 3).update(one_transition())
    raw = learner_with([0.0] * 3, [-100.0] * 3, clip_target=False).update(one_transition())
    assert clipped["q_loss"] == pytest.approx(low**2)
    assert raw["q_loss"] == pytest.approx((-1.0 + GAMMA * -100.0) ** 2)
    positive = learner_with([0.0] * 3, [5.0] * 3).update(one_transition(reward=0.0))
    assert positive["q_loss"] == pytest.approx(0.0)  # upper clip at 0


def test_huber_loss_is_linear_for_large_errors():
    metrics = learner_with([0.0] * 3, [-3.0] * 3, loss="huber").update(one_transition())
    error = abs(-1.0 + GAMMA * -3.0)
    assert metrics["q_loss"] == pytest.approx(error - 0.5)


def test_a_gradient_step_moves_q_toward_the_target():
    torch.manual_seed(0)
    dqn = make_learner(DQN, DQNConfig(hidden_sizes=(16,)), discrete_info(), GAMMA)
    batch = one_transition(reward=0.0, terminated=True, action=1)
    before = dqn.update(batch)["q_loss"]
    for _ in range(100):
        after = dqn.update(batch)["q_loss"]
    assert after < 0.1 * before


def test_the_target_update_copies_with_tau_one_and_blends_otherwise():
    dqn = learner_with([1.0, 1.0, 1.0], [0.0, 0.0, 0.0])
    dqn.targets.update()
    torch.testing.assert_close(dqn.q_target[-1].bias, dqn.q[-1].bias)
    blend = learner_with([1.0, 1.0, 1.0], [0.0, 0.0, 0.0], tau=0.25)
    blend.targets.update()
    torch.testing.assert_close(blend.q_target[-1].bias, torch.full((3,), 0.25))


def test_policy_returns_index_rows_greedy_and_epsilon_greedy_explores():
    dqn = learner_with([0.0, 0.0, 1.0], [0.0] * 3)
    obs, goal = np.zeros((500, 2), np.float32), np.zeros((500, 2), np.float32)
    greedy = dqn.policy().act(obs, goal)
    assert greedy.shape == (500, 1) and np.all(greedy == 2.0)
    explore = EpsilonGreedy(3, start=1.0, end=0.1, decay_steps=10**6)
    explored = explore.select(dqn.policy(), obs, goal, np.random.default_rng(0))
    assert set(np.unique(explored).tolist()) == {0.0, 1.0, 2.0}
    assert explore.steps == 500


def test_epsilon_falls_linearly_then_stays():
    def eps(start, end, decay, steps):
        e = EpsilonGreedy(2, start, end, decay)
        e.steps = steps
        return e.epsilon

    assert [eps(1.0, 0.2, 100, s) for s in (0, 50, 100, 10**6)] == pytest.approx(
        [1.0, 0.6, 0.2, 0.2]
    )
    assert eps(1.0, 0.05, 0, 0) == 0.05


def test_state_dict_round_trips_keep_the_weights_and_the_exploration_clock():
    a = make_learner(DQN, DQNConfig(hidden_sizes=(8,)), discrete_info(), GAMMA)
    b = make_learner(DQN, DQNConfig(hidden_sizes=(8,)), discrete_info(), GAMMA)
    b.load_state_dict(a.state_dict())
    x = torch.randn(5, 4)
    torch.testing.assert_close(b.q(x), a.q(x))
    clock = EpsilonGreedy(3, 1.0, 0.1, 100)
    clock.select(a.policy(), np.zeros((7, 2)), np.zeros((7, 2)), np.random.default_rng(0))
    restored = EpsilonGreedy(3, 1.0, 0.1, 100)
    restored.load_state_dict(clock.state_dict())
    assert restored.steps == 7 and restored.epsilon == clock.epsilon


def test_dqn_refuses_continuous_actions_and_bad_config():
    box = GoalEnvInfo(2, 2, 1, 10, np.array([-1.0]), np.array([1.0]), None)
    with pytest.raises(ValueError, match="--algo ddpg"):
        make_learner(DQN, DQNConfig(), box, GAMMA)
    with pytest.raises(ConfigError, match="unknown learner.loss 'l1': choose one of mse, huber"):
        replace(TrainConfig(), {"algo": "dqn", "learner.loss": "l1"})
    with pytest.raises(ConfigError, match="epsilon_end"):
        replace(TrainConfig(), {"learner.epsilon_end": 1.5})


def test_cli_trains_and_evaluates_dqn_on_bit_flipping(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(
        ["train", "--env", "BitFlipping-v0", "--env-kwargs", '{"n_bits": 4}', "--algo", "dqn"]
        + ["--total-steps", "300", "--num-envs", "4", "--out", str(out)]
        + ["--set", "cycles_per_epoch=5", "--set", "updates_per_cycle=2", "--set", "batch_size=32"]
    )
    assert code == 0
    saved = json.loads((out / "config.json").read_text())
    assert saved["algo"] == "dqn" and saved["env_kwargs"] == {"n_bits": 4}
    assert saved["learner"]["double"] is True and "dqn" not in saved
    capsys.readouterr()
    assert main(["eval", str(out), "--episodes", "8", "--json"]) == 0
    figures = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert figures["episodes"] == 8 and 1.0 <= figures["mean_length"] <= 4.0

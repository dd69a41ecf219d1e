"""Double DQN: targets, losses, clipping, exploration schedule, config and CLI wiring."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from torch import nn

from hindsight.algos.common import target_bounds
from hindsight.algos.dqn import DQN, linear_epsilon
from hindsight.cli import main
from hindsight.config import ConfigError, DQNConfig, TrainConfig, replace
from hindsight.envs import GoalEnvInfo
from hindsight.replay import TransitionBatch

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


def constant_net(values: list[float]) -> nn.Linear:
    """A Q network that ignores its input and returns `values` for every row."""
    net = nn.Linear(4, len(values))
    with torch.no_grad():
        net.weight.zero_()
        net.bias.copy_(torch.tensor(values))
    return net


def learner_with(online: list[float], target: list[float], clip: bool = True, **cfg) -> DQN:
    """Clipped, by default, to the bounds of -1/0 rewards (what the trainer derives for them)."""
    bounds = target_bounds((-1.0, 0.0), GAMMA) if clip else None
    dqn = DQN(DQNConfig(**cfg), discrete_info(), GAMMA, target_bounds=bounds)
    dqn.q, dqn.q_target = constant_net(online), constant_net(target)
    dqn.optim = torch.optim.SGD(dqn.q.parameters(), lr=0.0)
    return dqn


def one_transition(reward: float = -1.0, terminated: bool = False, action: int = 0):
    return TransitionBatch(
        observation=np.zeros((1, 2), np.float32),
        goal=np.zeros((1, 2), np.float32),
        action=np.array([[action]], np.float32),
        reward=np.array([reward], np.float32),
        next_observation=np.zeros((1, 2), np.float32),
        terminated=np.array([terminated]),
        relabeled=np.array([False]),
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
    raw = learner_with([0.0] * 3, [-100.0] * 3, clip=False).update(one_transition())
    assert clipped["q_loss"] == pytest.approx(low**2)
    assert raw["q_loss"] == pytest.approx((-1.0 + GAMMA * -100.0) ** 2)
    positive = learner_with([0.0] * 3, [5.0] * 3).update(one_transition(reward=0.0))
    assert positive["q_loss"] == pytest.approx(0.0)  # upper clip at 0


def test_huber_loss_is_linear_for_large_errors():
    metrics = learner_with([0.0] * 3, [-3.0] * 3, loss="huber").update(one_transition())
    error = abs(-1.0 + GAMMA * -3.0)
    assert metrics["q_loss"] == pytest.approx(error - 0.5)


def test_a_gradient_step_moves_q_toward_the_target():
    dqn = DQN(DQNConfig(hidden_sizes=(16,)), discrete_info(), GAMMA)
    batch = one_transition(reward=0.0, terminated=True, action=1)
    before = dqn.update(batch)["q_loss"]
    for _ in range(50):
        after = dqn.update(batch)["q_loss"]
    assert after < 0.1 * before


def test_update_targets_copies_with_polyak_zero_and_blends_otherwise():
    dqn = learner_with([1.0, 1.0, 1.0], [0.0, 0.0, 0.0])
    dqn.update_targets()
    torch.testing.assert_close(dqn.q_target.bias, dqn.q.bias)
    blend = learner_with([1.0, 1.0, 1.0], [0.0, 0.0, 0.0], polyak=0.75)
    blend.update_targets()
    torch.testing.assert_close(blend.q_target.bias, torch.full((3,), 0.25))


def test_act_returns_index_rows_greedy_or_epsilon_greedy():
    dqn = learner_with([0.0, 0.0, 1.0], [0.0] * 3, epsilon_start=1.0, epsilon_decay_steps=10**6)
    obs, goal = np.zeros((500, 2), np.float32), np.zeros((500, 2), np.float32)
    greedy = dqn.act(obs, goal, False, np.random.default_rng(0))
    assert greedy.shape == (500, 1) and np.all(greedy == 2.0)
    assert dqn.explore_steps == 0  # evaluation does not advance the schedule
    explored = dqn.act(obs, goal, True, np.random.default_rng(0))
    assert set(np.unique(explored).tolist()) == {0.0, 1.0, 2.0}
    assert dqn.explore_steps == 500


def test_epsilon_falls_linearly_then_stays():
    cfg = DQNConfig(epsilon_start=1.0, epsilon_end=0.2, epsilon_decay_steps=100)
    assert [linear_epsilon(cfg, s) for s in (0, 50, 100, 10**6)] == pytest.approx(
        [1.0, 0.6, 0.2, 0.2]
    )
    assert linear_epsilon(DQNConfig(epsilon_end=0.05, epsilon_decay_steps=0), 0) == 0.05


def test_state_dict_round_trip_keeps_the_exploration_clock():
    a = DQN(DQNConfig(hidden_sizes=(8,)), discrete_info(), GAMMA)
    a.act(np.zeros((7, 2)), np.zeros((7, 2)), True, np.random.default_rng(0))
    b = DQN(DQNConfig(hidden_sizes=(8,)), discrete_info(), GAMMA)
    b.load_state_dict(a.state_dict())
    assert b.explore_steps == 7 and b.epsilon == a.epsilon
    x = torch.randn(5, 4)
    torch.testing.assert_close(b.q(x), a.q(x))


def test_dqn_refuses_continuous_actions_and_bad_config():
    box = GoalEnvInfo(2, 2, 1, 10, np.array([-1.0]), np.array([1.0]), None)
    with pytest.raises(ValueError, match="--algo ddpg"):
        DQN(DQNConfig(), box, GAMMA)
    with pytest.raises(ConfigError, match="huber' or 'mse"):
        replace(TrainConfig(), {"algo": "dqn", "dqn.loss": "l1"})
    with pytest.raises(ConfigError, match="epsilon_end"):
        replace(TrainConfig(), {"dqn.epsilon_end": 1.5})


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
    assert saved["dqn"]["double"] is True
    capsys.readouterr()
    assert main(["eval", str(out), "--episodes", "8", "--json"]) == 0
    figures = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert figures["episodes"] == 8 and 1.0 <= figures["mean_length"] <= 4.0

"""encoder.kind = gru: a GRU over the observations only, the goal joined after it; a hidden
state per env that restarts with each episode; burn-in without gradient; DDPG and TD3 train
the GRU through their critics and save it with the run."""

from __future__ import annotations

import dataclasses
from typing import cast

import numpy as np
import pytest
import torch

from hindsight.algos.ddpg import DDPG
from hindsight.algos.encoder import InputEncoder
from hindsight.algos.factory import build_encoder, build_learner
from hindsight.algos.recurrent import GRUEncoder
from hindsight.algos.td3 import TD3
from hindsight.config import DDPGConfig, EncoderConfig, TD3Config, TrainConfig, replace
from hindsight.config.checks import ConfigError
from hindsight.config.learners import section_of
from hindsight.envs import inspect_goal_env, make_env, make_vector_env
from hindsight.policy import load
from hindsight.replay import HerSampler
from hindsight.replay.draw import SequenceDraw
from hindsight.replay.relabel import HindsightGoals
from hindsight.replay.rewards import GoalReward
from hindsight.replay.target import OneStepTarget
from hindsight.runio.checkpoint import load_checkpoint
from hindsight.training.rollout import collect_episodes
from hindsight.training.runs import resume, train
from hindsight.types import SequenceWindow
from tests.helpers import BOX_INFO, exact_match_reward, flat, tagged_storage

ENV = "benchmarks.memory_envs:flipped_line"
TAGGED_INFO = dataclasses.replace(
    BOX_INFO,
    obs_dim=2,
    goal_dim=3,
    action_dim=1,
    action_low=np.array([-1.0], np.float32),
    action_high=np.array([1.0], np.float32),
)
"""The dimensions of `tagged_storage` (observation (e, t), goal 3-D, 1-D action)."""


def gru(obs_dim: int = 3, goal_dim: int = 2, hidden: int = 4) -> GRUEncoder:
    torch.manual_seed(0)
    return GRUEncoder(obs_dim, goal_dim, hidden)


def test_the_goal_never_enters_the_hidden_state(rng):
    a, b = gru(), gru()
    for _ in range(5):
        obs = rng.normal(size=(3, 3))
        x = a.encode(obs, rng.normal(size=(3, 2)))
        y = b.encode(obs, rng.normal(size=(3, 2)) * 10)
    torch.testing.assert_close(a.hidden, b.hidden)
    torch.testing.assert_close(x[:, :4], y[:, :4])
    assert not torch.equal(x[:, 4:], y[:, 4:])


def test_begin_episodes_zeroes_only_the_rows_that_start_over(rng):
    encoder = gru()
    encoder.encode(rng.normal(size=(3, 3)), np.zeros((3, 2)))
    assert encoder.hidden is not None
    before = encoder.hidden.clone()
    encoder.begin_episodes(np.array([False, True, False]))
    assert torch.equal(encoder.hidden[1], torch.zeros(4))
    assert torch.equal(encoder.hidden[[0, 2]], before[[0, 2]]) and before.abs().sum() > 0
    encoder.encode(rng.normal(size=(2, 3)), np.zeros((2, 2)))  # a new number of rows
    assert encoder.hidden.shape == (2, 4)


def window_of(observation: np.ndarray, first_step: int, burn_in: int) -> SequenceWindow:
    S, W, _ = observation.shape
    steps = first_step + np.arange(W)
    return SequenceWindow(
        observation=observation,
        started=np.broadcast_to(steps >= 0, (S, W)).copy(),
        valid=np.ones(S * (W - burn_in - 1), np.bool_),
        burn_in=burn_in,
    )


def test_training_windows_reproduce_the_hidden_states_of_acting(rng):
    """A window that reaches back before the episode start keeps a zero state there, so its
    states equal those of a rollout that began the episode with `begin_episodes`."""
    episode = rng.normal(size=(2, 6, 3)).astype(np.float32)
    padded = np.concatenate([np.repeat(episode[:, :1], 3, axis=1), episode], axis=1)
    encoder = gru()
    states = encoder.unroll(encoder.gru, window_of(padded, first_step=-3, burn_in=4))
    encoder.begin_episodes(np.ones(2, np.bool_))
    acted = [encoder.encode(episode[:, t], np.zeros((2, 2)))[:, :4] for t in range(6)]
    assert torch.equal(states[:, :3], torch.zeros(2, 3, 4))  # before the episode start
    torch.testing.assert_close(states[:, 3:], torch.stack(acted, 1))


def test_burn_in_steps_run_without_gradient_and_the_rest_with_it(rng):
    encoder = gru()
    calls: list[bool] = []
    encoder.gru.register_forward_hook(lambda *_: calls.append(torch.is_grad_enabled()))
    window = window_of(rng.normal(size=(2, 7, 3)).astype(np.float32), first_step=0, burn_in=3)
    states = encoder.unroll(encoder.gru, window)
    assert calls == [False] * 3 + [True] * 4
    states[:, 3:].sum().backward()
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in encoder.parameters())


def sequence_batch(prob: float):
    storage = tagged_storage([6, 2, 4], 6)
    sampler = HerSampler(
        goals=HindsightGoals("future", prob),
        target=OneStepTarget(GoalReward(exact_match_reward), 0.98),
        draw=SequenceDraw(3, 2),
    )
    return sampler.sample(storage, 60, np.random.default_rng(0))


def test_relabeled_goals_leave_the_encoded_states_unchanged_and_padding_is_dropped():
    plain, relabeled = sequence_batch(0.0), sequence_batch(1.0)
    encoder = gru(obs_dim=2, goal_dim=3)
    a, b = encoder.encode_batch(plain), encoder.encode_batch(relabeled)
    n = int(plain.sequence.valid.sum())
    assert n < len(plain) and a.inputs.shape == (n, 4 + 3) and a.reward.shape == (n, 1)
    torch.testing.assert_close(a.inputs[:, :4], b.inputs[:, :4])
    torch.testing.assert_close(a.next_inputs[:, :4], b.next_inputs[:, :4])
    assert not torch.equal(a.inputs[:, 4:], b.inputs[:, 4:])


@pytest.mark.parametrize("cls, section", [(DDPG, "ddpg"), (TD3, "td3")])
def test_the_critic_trains_the_gru_and_the_target_gru_follows_by_tau(cls, section):
    config = replace(TrainConfig(algo="ddpg"), {"algo": section, "encoder.kind": "gru"})
    info = TAGGED_INFO
    learner = build_learner(config, info)
    assert isinstance(learner, cls)
    encoder = learner.encoder
    online, target = flat(encoder.gru), flat(encoder.gru_target)
    for _ in range(2):  # TD3 moves its targets after every second critic step
        learner.update(sequence_batch(0.5))
        if learner.targets is not None:  # DDPG's, which the trainer moves; TD3 moves its own
            learner.targets.update()
    assert not torch.equal(online, flat(encoder.gru))
    tau = (
        section_of(config, DDPGConfig) if section == "ddpg" else section_of(config, TD3Config)
    ).tau
    moved = flat(encoder.gru_target) - target
    assert moved.abs().sum() > 0 and moved.abs().max() <= tau * 2


def test_the_learner_state_carries_the_gru_so_a_loaded_policy_acts_the_same(rng):
    config = replace(TrainConfig(algo="ddpg"), {"encoder.kind": "gru"})
    info = TAGGED_INFO
    trained = cast(DDPG, build_learner(config, info))
    fresh = cast(DDPG, build_learner(config, info))
    trained.update(sequence_batch(0.5))
    fresh.load_state_dict(trained.state_dict())
    obs, goal = rng.normal(size=(4, 3, 2)), rng.normal(size=(4, 3, 3))
    a = [trained.policy().act(obs[t], goal[t]) for t in range(4)]
    b = [fresh.policy().act(obs[t], goal[t]) for t in range(4)]
    np.testing.assert_array_equal(a, b)
    snapshot = trained.policy().snapshot()
    snapshot.begin_episodes(np.ones(3, np.bool_))
    trained.policy().begin_episodes(np.ones(3, np.bool_))
    np.testing.assert_array_equal(
        snapshot.act(obs[0], goal[0]), trained.policy().act(obs[0], goal[0])
    )


def test_the_rollout_restarts_the_hidden_state_at_every_episode():
    """Two collections from the same seed act identically: the second does not inherit the
    first's last hidden state, and the states match a zero-started GRU over each episode."""
    info = inspect_goal_env(make_env(ENV), horizon=6)
    envs = make_vector_env(ENV, 2, info=info)
    config = replace(TrainConfig(algo="ddpg"), {"encoder.kind": "gru", "horizon": 6})
    actor = cast(DDPG, build_learner(config, info)).policy()
    encoder = cast(GRUEncoder, actor.encoder)  # encoder.kind=gru
    first, _ = collect_episodes(envs, actor, info, None, np.random.default_rng(0), seed=3)
    assert encoder.hidden is not None
    hidden = encoder.hidden.clone()
    second, _ = collect_episodes(envs, actor, info, None, np.random.default_rng(0), seed=3)
    np.testing.assert_array_equal(first.action, second.action)
    window = window_of(first.observation[:, :6], first_step=0, burn_in=0)
    torch.testing.assert_close(encoder.unroll(encoder.gru, window)[:, -1], hidden)


@pytest.mark.parametrize(
    "overrides, message",
    [
        ({"encoder.gru_hidden": 0}, "encoder.gru_hidden must be >= 1"),
        ({"encoder.burn_in": -1}, "encoder.burn_in must be >= 0"),
        ({"encoder.sequence_length": 0}, "encoder.sequence_length must be >= 1"),
        ({"encoder.kind": "lstm"}, "choose one of mlp, gru"),
        ({"encoder.stack": 3}, "drop encoder.stack=3"),
        ({"algo": "sac"}, "encoder.kind=gru is not supported with algo sac"),
        ({"replay.n_step": 3}, "drop replay.n_step"),
    ],
)
def test_bad_or_incompatible_gru_settings_are_refused_with_the_fix(overrides, message):
    with pytest.raises(ConfigError, match=message):
        replace(TrainConfig(algo="ddpg"), {"encoder.kind": "gru", **overrides})


def test_the_factory_builds_the_gru_for_kind_gru_and_leaves_mlp_alone():
    config = TrainConfig(algo="ddpg", encoder=EncoderConfig(kind="gru", gru_hidden=5))
    assert build_encoder(config, BOX_INFO).out_dim == 5 + BOX_INFO.goal_dim
    plain = build_learner(TrainConfig(algo="ddpg"), BOX_INFO)
    assert cast(InputEncoder, plain.encoder).parameters() == [] and isinstance(plain, DDPG)


def tiny_run(out, steps: int) -> TrainConfig:
    """FetchReach, as the resume tests run it (its env generators are all captured)."""
    return TrainConfig(
        env_id="FetchReach-v4",
        algo="ddpg",
        seed=5,
        total_steps=steps,
        num_envs=2,
        cycles_per_epoch=2,
        updates_per_cycle=5,
        batch_size=32,
        eval_episodes=2,
        save_storage=True,
        progress="none",
        out=str(out),
        encoder=EncoderConfig(kind="gru", gru_hidden=8, burn_in=2, sequence_length=3),
    )


@pytest.mark.slow
def test_a_resumed_gru_run_continues_bit_for_bit_and_its_policy_loads(tmp_path, rng):
    train(tiny_run(tmp_path / "whole", 400))
    train(tiny_run(tmp_path / "split", 200))
    resume(tmp_path / "split", {"total_steps": 400})
    a, b = load_checkpoint(tmp_path / "whole"), load_checkpoint(tmp_path / "split")
    for part in ("gru", "gru_target"):
        for key, value in a["learner"]["normalizer"][part].items():
            assert torch.equal(value, b["learner"]["normalizer"][part][key]), (part, key)
    policy = load(tmp_path / "whole")
    dims = policy.env_info
    obs = [
        {"observation": rng.normal(size=dims.obs_dim), "desired_goal": np.zeros(dims.goal_dim)}
        for _ in range(2)
    ]
    first = policy.act(obs[0])
    assert not np.array_equal(policy.act(obs[0]), first)  # it remembers the first step
    policy.reset()  # a new episode: the same first observation acts as before
    np.testing.assert_array_equal(policy.act(obs[0]), first)

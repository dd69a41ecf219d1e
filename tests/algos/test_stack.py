"""encoder.stack = N: stacks rebuilt from storage indices, padded at episode starts, the goal
after the stack so relabeling leaves it valid."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hindsight.algos.stack import StackEncoder
from hindsight.config import (
    EncoderConfig,
    ExplorationConfig,
    NormalizerConfig,
    ReplayConfig,
    TrainConfig,
    replace,
)
from hindsight.replay import HerSampler
from hindsight.replay.relabel import HindsightGoals
from hindsight.replay.rewards import GoalReward
from hindsight.replay.stack import ObservationStack, history_steps
from hindsight.replay.target import target_for
from hindsight.training.runs import train
from tests.helpers import exact_match_reward, tagged_storage

HORIZON = 6


def test_history_steps_repeat_the_first_step_at_episode_starts():
    steps = np.array([0, 1, 2, 5])
    assert history_steps(steps, 3).tolist() == [[0, 0], [0, 0], [0, 1], [3, 4]]


def draw(prob: float, stack: int = 3, seed: int = 0, replay: ReplayConfig | None = None):
    storage = tagged_storage(LENGTHS, HORIZON)  # observation[e, t] = (e, t)
    sampler = HerSampler(
        goals=HindsightGoals("future", prob),
        target=target_for(replay or ReplayConfig(), GoalReward(exact_match_reward), 0.98),
        stack=ObservationStack.of(stack),
    )
    return sampler.sample(storage, 512, np.random.default_rng(seed))


LENGTHS = [6, 2, 4]


def test_the_history_is_the_same_episode_s_previous_observations():
    batch = draw(0.8)
    episode, step = batch.observation[:, 0], batch.observation[:, 1]
    assert batch.history.shape == (512, 2, 2) and batch.next_history.shape == (512, 2, 2)
    assert (batch.history[..., 0] == episode[:, None]).all()  # never another episode's
    np.testing.assert_array_equal(batch.history[..., 1], history_steps(step.astype(int), 3))
    np.testing.assert_array_equal(
        batch.next_history[..., 1], history_steps(step.astype(int) + 1, 3)
    )
    np.testing.assert_array_equal(batch.next_history[:, -1], batch.observation)
    assert (step == 0).any()  # the padded case is exercised


def test_relabeling_changes_the_goal_only_never_the_stack():
    plain, relabeled = draw(0.0), draw(1.0)  # same seed: the same (episode, step) draws
    np.testing.assert_array_equal(plain.observation, relabeled.observation)
    np.testing.assert_array_equal(plain.history, relabeled.history)
    assert not np.array_equal(plain.goal, relabeled.goal)
    encoder = StackEncoder(obs_dim=2, goal_dim=3, stack=3)
    a, b = encoder.encode_batch(plain), encoder.encode_batch(relabeled)
    stack_width = 3 * 2
    assert a.inputs.shape == (512, stack_width + 3)
    np.testing.assert_array_equal(a.inputs[:, :stack_width], b.inputs[:, :stack_width])
    np.testing.assert_array_equal(a.next_inputs[:, :stack_width], b.next_inputs[:, :stack_width])


def test_acting_frames_roll_and_restart_padded_in_the_rows_that_begin_episodes():
    encoder = StackEncoder(obs_dim=1, goal_dim=1, stack=3)
    goal = np.zeros((2, 1))
    encoder.begin_episodes(np.ones(2, np.bool_))
    for t in range(4):
        encoded = encoder.encode(np.full((2, 1), float(t)), goal)
    assert encoded[:, :3].tolist() == [[1.0, 2.0, 3.0]] * 2  # identity normaliser when fresh
    encoder.begin_episodes(np.array([False, True]))
    encoded = encoder.encode(np.full((2, 1), 4.0), goal)
    assert encoded[:, :3].tolist() == [[2.0, 3.0, 4.0], [4.0, 4.0, 4.0]]


@pytest.mark.slow
def test_a_run_with_a_stack_trains_end_to_end(tmp_path):
    config = TrainConfig(
        env_id="FetchReach-v4",
        algo="ddpg",
        total_steps=200,
        cycles_per_epoch=2,
        updates_per_cycle=3,
        eval_episodes=2,
        progress="none",
        out=str(tmp_path),
        exploration=ExplorationConfig(kind="ou"),
        encoder=EncoderConfig(stack=3),
    )
    run = train(config)
    assert run.env_steps >= 200 and (tmp_path / "progress.csv").exists()


def pick(batch, e: int, t: int) -> int:
    """The first sample of transition (e, t); the tagged layout always draws each one."""
    hits = np.flatnonzero((batch.observation == [e, t]).all(axis=1))
    assert hits.size, (e, t)
    return int(hits[0])


@pytest.mark.parametrize("prob", [0.0, 1.0])
def test_an_n_step_sample_stacks_the_observations_before_its_bootstrap_state_t_plus_k(prob):
    batch = draw(prob, replay=ReplayConfig(n_step=3))
    episode, step = batch.observation[:, 0].astype(int), batch.observation[:, 1].astype(int)
    next_step = batch.next_observation[:, 1].astype(int)
    k = next_step - step  # no goal ends an episode here: windows stop at the episode end only
    np.testing.assert_array_equal(k, np.minimum(3, np.asarray(LENGTHS)[episode] - step))
    assert batch.next_history.shape == (512, 2, 2)
    assert (batch.next_history[..., 0] == episode[:, None]).all()
    np.testing.assert_array_equal(batch.next_history[..., 1], history_steps(next_step, 3))
    np.testing.assert_array_equal(batch.history[..., 1], history_steps(step, 3))
    # By hand: s_0 of episode 0 bootstraps from s_3, stacked after s_1, s_2 (not s_-1, s_0
    # before t+1); windows cut at the end of episodes 1 (length 2) and 2 (length 4).
    for (e, t), after, stack in [
        ((0, 0), [0, 3], [[0, 1], [0, 2]]),
        ((1, 1), [1, 2], [[1, 0], [1, 1]]),
        ((2, 2), [2, 4], [[2, 2], [2, 3]]),
    ]:
        i = pick(batch, e, t)
        assert batch.next_observation[i].tolist() == after
        assert batch.next_history[i].tolist() == stack
    assert batch.relabeled.all() == (prob == 1.0)


def test_a_lambda_sample_stacks_each_of_its_bootstrap_states():
    batch = draw(0.8, replay=ReplayConfig(n_step=3, n_step_mode="lambda"))
    assert batch.next_observation.shape == (512, 3, 2)
    assert batch.next_history.shape == (512, 3, 2, 2)
    next_step = batch.next_observation[..., 1].astype(int)  # s_t+1..s_t+3, clamped to the end
    np.testing.assert_array_equal(batch.next_history[..., 1], history_steps(next_step, 3))
    assert (batch.next_history[..., 0] == batch.observation[:, None, None, 0]).all()
    i = pick(batch, 0, 0)
    assert batch.next_history[i, :, :, 1].tolist() == [[0, 0], [0, 1], [1, 2]]


@pytest.mark.parametrize("mode", ["fixed", "lambda"])
def test_the_stack_encoder_feeds_the_bootstrap_states_stack_to_the_target(mode):
    batch = draw(0.5, replay=ReplayConfig(n_step=3, n_step_mode=mode))
    encoder = StackEncoder(obs_dim=2, goal_dim=3, stack=3, config=NormalizerConfig(clip=10.0))
    encoded = encoder.encode_batch(batch)  # a fresh normaliser is the identity
    bootstrap = batch.next_observation.reshape(-1, 2)  # row b * K + k
    frames = np.concatenate([batch.next_history.reshape(-1, 2, 2), bootstrap[:, None]], 1)
    np.testing.assert_allclose(encoded.next_inputs[:, :6], frames.reshape(-1, 6))
    goals = np.repeat(batch.goal, bootstrap.shape[0] // 512, axis=0)
    np.testing.assert_allclose(encoded.next_inputs[:, 6:], goals)
    assert encoded.discount.shape == ((512, 3) if mode == "lambda" else (512, 1))


def test_the_stack_encoder_keeps_importance_weights_and_per_dimension_rewards():
    batch = draw(0.5)
    batch = dataclasses.replace(
        batch,
        weight=np.linspace(0.1, 1.0, 512, dtype=np.float32),
        reward=np.stack([batch.reward, 2 * batch.reward], axis=1),  # [B, D = 2]
    )
    encoded = StackEncoder(obs_dim=2, goal_dim=3, stack=3).encode_batch(batch)
    assert encoded.weight is not None and encoded.weight.shape == (512, 1)
    assert encoded.reward.shape == (512, 2) and encoded.discount.shape == (512, 1)


@pytest.mark.parametrize("mode", ["fixed", "lambda"])
def test_a_run_with_a_stack_and_n_step_returns_trains_end_to_end(tmp_path, mode):
    config = replace(
        TrainConfig(algo="ddpg"),
        {
            "env_id": "tests.toy_envs:WidePointGoalEnv",
            "total_steps": 60,
            "cycles_per_epoch": 3,
            "updates_per_cycle": 2,
            "batch_size": 32,
            "eval_episodes": 1,
            "progress": "none",
            "out": str(tmp_path),
            "learner.hidden_sizes": [16],
            "encoder.stack": 3,
            "replay.n_step": 3,
            "replay.n_step_mode": mode,
        },
    )
    run = train(config)
    assert run.env_steps >= 60 and np.isfinite(run.history[-1]["critic_loss"])

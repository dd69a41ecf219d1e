"""encoder.stack = N: stacks rebuilt from storage indices, padded at episode starts, the goal
after the stack so relabeling leaves it valid."""

from __future__ import annotations

import numpy as np

from hindsight.algos.stack import StackEncoder
from hindsight.config import EncoderConfig, ExplorationConfig, TrainConfig
from hindsight.replay import HerSampler
from hindsight.replay.stack import history_steps
from hindsight.train import train
from tests.helpers import exact_match_reward, tagged_storage

HORIZON = 6


def test_history_steps_repeat_the_first_step_at_episode_starts():
    steps = np.array([0, 1, 2, 5])
    assert history_steps(steps, 3).tolist() == [[0, 0], [0, 0], [0, 1], [3, 4]]


def draw(prob: float, stack: int = 3, seed: int = 0):
    storage = tagged_storage([6, 2, 4], HORIZON)  # observation[e, t] = (e, t)
    sampler = HerSampler(exact_match_reward, "future", prob, gamma=0.98, stack=stack)
    return sampler.sample(storage, 512, np.random.default_rng(seed))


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


def test_a_run_with_a_stack_trains_end_to_end(tmp_path):
    config = TrainConfig(
        env_id="FetchReach-v4",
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

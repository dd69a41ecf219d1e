"""What a sample's TD target is made of: the reward for its goal, the discount, the state it
bootstraps from, one step ahead or over a window.

Tagged storage (tests.helpers): s_t of episode e has observation (e, t) and achieved goal
(e, t, 0). Samples here are placed by hand, so each expectation is a hand computation.
"""

from __future__ import annotations

import numpy as np
import pytest

from hindsight.config import ReplayConfig
from hindsight.replay.rewards import GoalReward, VectorReward
from hindsight.replay.target import LambdaTarget, NStepTarget, OneStepTarget, target_for
from hindsight.replay.termination import TerminationRule
from hindsight.replay.vector_reward import per_dimension_reward
from hindsight.replay.window import ReturnWindow
from tests.helpers import exact_match_reward, tagged_storage

GAMMA = 0.5
REWARD = GoalReward(exact_match_reward)


def at(episode: list[int], step: list[int], goal_step: list[int]):
    """Samples (episode, step) of episodes of lengths 5 and 3 whose goal is the achieved
    goal of state goal_step of their own episode, and their rows s_t, s_t+1."""
    storage = tagged_storage([5, 3], horizon=6)
    e, t = np.array(episode), np.array(step)
    goal = storage.achieved_goal[e, np.array(goal_step)]
    rows = storage.packed[e[:, None], t[:, None] + np.arange(2)]
    return storage, e, t, rows, goal


def call(target, storage, e, t, rows, goal, relabeled=None, seed=0):
    relabeled = np.ones(e.shape[0], bool) if relabeled is None else relabeled
    return target(storage, e, t, rows, goal, relabeled, np.random.default_rng(seed))


def test_the_one_step_reward_is_earned_on_arrival_at_the_next_state():
    storage, e, t, rows, goal = at([0, 0], [1, 1], [2, 3])
    out = call(OneStepTarget(REWARD, GAMMA), storage, e, t, rows, goal)
    np.testing.assert_array_equal(out.reward, [0.0, -1.0])  # s_2 reaches goal 2, not goal 3
    np.testing.assert_array_equal(out.next_observation, [[0, 2], [0, 2]])
    np.testing.assert_array_equal(out.next_steps, [2, 2])


def test_the_one_step_discount_is_gamma_and_zero_where_the_goal_s_episode_ended():
    storage, e, t, rows, goal = at([1, 1], [2, 1], [3, 3])
    storage.terminated[1, 2] = True  # episode 1 ended after step 2 on success
    storage.success[1, 2] = 1.0
    real = np.array([False, False])
    out = call(OneStepTarget(REWARD, GAMMA), storage, e, t, rows, goal, real)
    np.testing.assert_array_equal(out.terminated, [True, False])
    np.testing.assert_array_equal(out.discount, [0.0, GAMMA])
    assert out.discount.dtype == np.float32


def test_an_n_step_window_stops_at_the_episode_end_and_bootstraps_from_there():
    storage, e, t, rows, goal = at([0], [3], [0])  # steps 3 and 4 remain of length 5
    target = NStepTarget(ReturnWindow(REWARD, GAMMA, n=3))
    out = call(target, storage, e, t, rows, goal)
    np.testing.assert_allclose(out.reward, [-1 - GAMMA])  # two rewards, no third
    np.testing.assert_allclose(out.discount, [GAMMA**2])
    np.testing.assert_array_equal(out.next_observation, [[0, 5]])
    assert not out.terminated.any() and out.next_steps.tolist() == [5]


def test_an_n_step_window_stops_at_the_step_that_reaches_the_goal():
    storage, e, t, rows, goal = at([0], [0], [2])
    rule = TerminationRule("success", reached=lambda a, g: exact_match_reward(a, g, {}) == 0)
    out = call(
        NStepTarget(ReturnWindow(REWARD, GAMMA, n=4, termination=rule)), storage, e, t, rows, goal
    )
    np.testing.assert_allclose(out.reward, [-1 + GAMMA * 0.0])  # r_0 = -1, r_1 = 0 at s_2
    np.testing.assert_array_equal(out.discount, [0.0])
    assert out.terminated.all() and out.next_steps.tolist() == [2]


def test_real_goals_only_gives_relabeled_samples_one_step_targets():
    storage, e, t, rows, goal = at([0, 0], [0, 0], [4, 4])
    target = NStepTarget(ReturnWindow(REWARD, GAMMA, n=3, real_goals_only=True))
    out = call(target, storage, e, t, rows, goal, np.array([True, False]))
    np.testing.assert_allclose(out.discount, [GAMMA, GAMMA**3])


def test_floating_windows_draw_their_length_from_the_generator():
    storage, e, t, rows, goal = at([0] * 200, [0] * 200, [5] * 200)
    out = call(
        NStepTarget(ReturnWindow(REWARD, GAMMA, n=3), floating=True), storage, e, t, rows, goal
    )
    assert set(out.next_steps.tolist()) == {1, 2, 3}


def test_the_lambda_target_bootstraps_at_every_step_of_the_window():
    storage, e, t, rows, goal = at([0], [0], [5])
    out = call(
        LambdaTarget(ReturnWindow(REWARD, GAMMA, n=3), td_lambda=0.5), storage, e, t, rows, goal
    )
    weight = np.array([1.0, 0.5, 0.25]) / 1.75
    returns = np.array([-1.0, -1.5, -1.75])
    np.testing.assert_allclose(out.reward, [weight @ returns], rtol=1e-6)
    np.testing.assert_allclose(out.discount, [weight * GAMMA ** np.arange(1, 4)], rtol=1e-6)
    assert out.next_observation.shape == (1, 3, 2) and out.next_steps.tolist() == [[1, 2, 3]]


def test_a_per_dimension_reward_keeps_one_column_per_goal_dimension():
    storage, e, t, rows, goal = at([0], [1], [2])
    goal[:, 1] = 9.0  # only the step dimension is missed
    out = call(
        OneStepTarget(VectorReward(per_dimension_reward(0.01)), GAMMA), storage, e, t, rows, goal
    )
    np.testing.assert_array_equal(out.reward, [[0.0, -1.0, 0.0]])


def test_a_discount_outside_zero_one_is_refused():
    with pytest.raises(ValueError, match=r"gamma must be in \(0, 1\]"):
        OneStepTarget(REWARD, 1.5)
    with pytest.raises(ValueError, match="gamma"):
        ReturnWindow(REWARD, 0.0, n=3)


def test_the_run_s_target_follows_replay_n_step_and_its_mode():
    assert isinstance(target_for(ReplayConfig(), REWARD, GAMMA), OneStepTarget)
    fixed = target_for(ReplayConfig(n_step=3, n_step_goals="real"), REWARD, GAMMA)
    assert isinstance(fixed, NStepTarget) and not fixed.floating and fixed.window.real_goals_only
    floating = target_for(ReplayConfig(n_step=2, n_step_mode="floating"), REWARD, GAMMA)
    assert isinstance(floating, NStepTarget) and floating.floating and floating.window.n == 2
    lam = target_for(ReplayConfig(n_step=3, n_step_mode="lambda", td_lambda=0.3), REWARD, GAMMA)
    assert isinstance(lam, LambdaTarget) and lam.td_lambda == 0.3


# The env's goal functions on replay's goals.

CAST = {"box32": np.float32, "box64": np.float64}
"""Goal spaces whose flat rows reach the env by a cast alone; the rest need the codec."""


GOALS = ["box32", "box64", "int", "grid", "discrete", "multibinary"]
"""Goal spaces of the synthetic task; the scalar ones also as an env that reads a column."""


@pytest.mark.parametrize(
    "goal, column",
    [(g, False) for g in GOALS] + [(g, True) for g in ("box32", "box64", "int", "discrete")],
)
def test_replay_calls_the_env_itself_where_a_cast_is_all_decoding_means(goal, column):
    from hindsight.envs.goal_env import FlatGoalEnv
    from hindsight.goal_functions import CastGoals, on_flat_goals
    from tests.envs.synthetic import CELLS, Encoding, LineGoalEnv

    env = FlatGoalEnv(LineGoalEnv(goal=goal), goal_layout="column" if column else "rows")
    cast = None if column or goal not in CAST else np.dtype(CAST[goal])
    assert env.goal_cast == cast
    fn = on_flat_goals(env, env.env_reward)
    assert isinstance(fn, CastGoals) == (cast is not None)
    # Every pair of cells: the env's rewards as through the codec (its own functions assert
    # they get goals in their own format, so a wrong dtype or shape fails here).
    achieved, desired = (g.ravel() for g in np.meshgrid(np.arange(CELLS), np.arange(CELLS)))
    codec = env.codecs["achieved_goal"]
    flat_ag, flat_dg = (codec.encode(Encoding(goal).encode(p)) for p in (achieved, desired))
    rewards = np.asarray(fn(flat_ag, flat_dg, {}))
    np.testing.assert_array_equal(rewards, env.compute_reward(flat_ag, flat_dg, {}))
    assert (rewards.reshape(-1) == 0).sum() == CELLS  # sparse: 0 only on the goal cell

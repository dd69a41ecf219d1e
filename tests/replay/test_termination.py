"""Which termination rule replay uses for a goal, found on a batch or from rollouts."""

from __future__ import annotations

import numpy as np
import pytest

from hindsight.envs import FlatGoalEnv, inspect_goal_env, make_env
from hindsight.goal_functions import BatchTerminated, TerminatedShapeError, answer_mode
from hindsight.replay.termination import TerminationRule, rule_for_env, terminated_by

LINE = "tests.envs.synthetic:LineGoalEnv"


def rule_for(**env_kwargs) -> TerminationRule:
    env = make_env(LINE, env_kwargs)
    info = inspect_goal_env(env)
    return rule_for_env(FlatGoalEnv(env, info.success_source, info.success_reward), info)


def test_detection_switches_to_success_and_keeps_it_through_crashes_until_success_goes_on():
    rule = rule_for(terminate_on_success=True)
    assert rule.mode == "detect" and rule.active == "stored"
    # Two episodes of horizon 4: one ends on success at step 2, one runs out unsuccessful.
    terminated = np.array([[0, 1, 0, 0], [0, 0, 0, 0]], bool)
    success = np.array([[0, 1, 1, 1], [0, 0, 0, 0]], np.float32)
    message = rule.observe(terminated, success, np.array([2, 4]))
    assert message is not None
    assert rule.active == "success" and "episodes end whenever they succeed" in message
    # An episode that ends without success (a crash) keeps its own flag: the rule stays.
    assert rule.observe(np.array([[1, 0, 0, 0]], bool), np.zeros((1, 4)), np.array([1])) is None
    assert rule.active == "success"
    # An episode that goes on after success: success does not end episodes.
    message = rule.observe(np.zeros((1, 4), bool), np.array([[1, 1, 0, 0]]), np.array([4]))
    assert message is not None
    assert rule.active == "stored" and "went on after success" in message


def test_a_crash_stays_terminal_under_any_goal_and_a_success_end_only_under_its_own():
    rule = rule_for()
    assert rule.active == "stored"  # no compute_terminated, nothing observed yet
    goals = np.zeros((4, 1), np.float32)
    stored = np.array([True, True, True, False])
    relabeled = np.array([True, True, False, True])
    success = np.array([False, True, True, False])  # row 0 crashed, rows 1-2 ended on success
    np.testing.assert_array_equal(
        rule(goals, goals, stored, relabeled, success), [True, False, True, False]
    )


def test_success_that_does_not_end_the_episode_means_a_continuing_goal():
    rule = rule_for()
    rule.observe(np.zeros((1, 4), bool), np.array([[0, 1, 1, 1]], np.float32), np.array([4]))
    assert rule.active == "stored"
    stored, relabeled = np.array([False, True]), np.array([True, False])
    goals = np.zeros((2, 1), np.float32)
    np.testing.assert_array_equal(rule(goals, goals, stored, relabeled, ~stored), [False, True])


def test_a_hand_built_sampler_calls_a_batch_reducing_compute_terminated_row_by_row():
    """HerSampler used directly (no trainer probe): a norm over the whole batch answers one
    scalar; the sampler checks it once and then asks row by row instead of spreading it."""

    def batch_norm(a, d, info):
        return bool(np.linalg.norm(a - d) == 0)

    done = BatchTerminated(batch_norm)
    achieved = np.array([[0.0], [1.0], [2.0], [3.0]])
    desired = np.array([[0.0], [5.0], [2.0], [5.0]])
    np.testing.assert_array_equal(done(achieved, desired, {}), [True, False, True, False])
    assert done.warning is not None
    assert done.rowwise and "not vectorised" in done.warning
    constant = BatchTerminated(lambda a, d, info: False)  # Fetch: a continuing task
    np.testing.assert_array_equal(constant(achieved, desired, {}), [False] * 4)
    assert not constant.rowwise and constant.warning is None
    with pytest.raises(ValueError, match=r"shape \(4, 1\).*shape \(4,\)"):
        BatchTerminated(lambda a, d, info: np.zeros((4, 1), bool))(achieved, desired, {})


def test_one_check_decides_whether_compute_terminated_is_vectorised():
    """`answer_mode` is the rule of both the start-up probe and a hand-built sampler."""
    achieved = np.array([[0.0], [1.0], [2.0], [3.0]])
    desired = np.array([[0.0], [5.0], [2.0], [5.0]])

    def vector(a, d, info):
        return np.linalg.norm(a - d, axis=-1) == 0

    def batch_norm(a, d, info):
        return bool(np.linalg.norm(a - d) == 0)

    assert answer_mode(vector, vector(achieved, desired, {}), achieved, desired, {}) == (
        "env",
        None,
    )
    assert answer_mode(lambda a, d, i: False, False, achieved, desired, {}) == ("env", None)
    mode, warning = answer_mode(batch_norm, False, achieved, desired, {})
    assert warning is not None
    assert mode == "env_rowwise" and "2 rows disagree" in warning
    with pytest.raises(TerminatedShapeError, match=r"shape \(4, 1\)"):
        answer_mode(vector, np.zeros((4, 1), bool), achieved, desired, {})


def test_a_rule_built_from_a_bare_function_ends_a_crash_for_any_goal():
    rule = terminated_by(lambda a, d, info: np.linalg.norm(a - d, axis=-1) == 0)
    goals = np.array([[0.0], [1.0], [2.0]])
    next_achieved = np.array([[0.0], [5.0], [5.0]])  # only row 0 reaches its goal
    stored = np.array([False, True, True])
    success = np.array([False, False, True])  # row 1 crashed, row 2 ended on success
    relabeled = np.ones(3, bool)
    np.testing.assert_array_equal(
        rule(next_achieved, goals, stored, relabeled, success), [True, True, False]
    )
    assert rule.active == "env"


def test_a_rule_without_the_function_its_mode_needs_is_refused():
    with pytest.raises(ValueError, match="needs a compute_terminated"):
        TerminationRule("env")
    with pytest.raises(ValueError, match="reached"):
        TerminationRule("detect")

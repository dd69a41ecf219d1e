"""Which termination rule replay uses for a goal, found on a batch or from rollouts."""

from __future__ import annotations

import numpy as np
import pytest

from hindsight.envs import FlatGoalEnv, TerminationRule, inspect_goal_env, make_env
from hindsight.envs.probes import probe_terminated

LINE = "tests.envs.synthetic:LineGoalEnv"


def rule_for(**env_kwargs) -> TerminationRule:
    env = make_env(LINE, env_kwargs)
    info = inspect_goal_env(env)
    return TerminationRule(FlatGoalEnv(env, info.success_source, info.success_reward), info)


def test_a_constant_scalar_answer_is_a_continuing_task_not_a_broken_function():
    g = np.arange(16.0).reshape(16, 1)
    goals = (g, g + 1.0, g + 100.0)  # (goals, other goals, far goals)
    assert probe_terminated(lambda a, d, i: False, goals) == ("env", None)
    mode, warning = probe_terminated(lambda a, d, i: bool(np.linalg.norm(a - d) == 0), goals)
    assert mode == "env_rowwise" and "not vectorised" in warning


def test_detection_switches_to_success_and_keeps_it_through_crashes_until_success_goes_on():
    rule = rule_for(terminate_on_success=True)
    assert rule.mode == "detect" and rule.active == "stored"
    # Two episodes of horizon 4: one ends on success at step 2, one runs out unsuccessful.
    terminated = np.array([[0, 1, 0, 0], [0, 0, 0, 0]], bool)
    success = np.array([[0, 1, 1, 1], [0, 0, 0, 0]], np.float32)
    message = rule.observe(terminated, success, np.array([2, 4]))
    assert rule.active == "success" and "episodes end whenever they succeed" in message
    # An episode that ends without success (a crash) keeps its own flag: the rule stays.
    assert rule.observe(np.array([[1, 0, 0, 0]], bool), np.zeros((1, 4)), np.array([1])) is None
    assert rule.active == "success"
    # An episode that goes on after success: success does not end episodes.
    message = rule.observe(np.zeros((1, 4), bool), np.array([[1, 1, 0, 0]]), np.array([4]))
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
    from hindsight.replay.terminated import BatchTerminated

    def batch_norm(a, d, info):
        return bool(np.linalg.norm(a - d) == 0)

    done = BatchTerminated(batch_norm)
    achieved = np.array([[0.0], [1.0], [2.0], [3.0]])
    desired = np.array([[0.0], [5.0], [2.0], [5.0]])
    np.testing.assert_array_equal(done(achieved, desired, {}), [True, False, True, False])
    assert done.rowwise and "not vectorised" in done.warning
    constant = BatchTerminated(lambda a, d, info: False)  # Fetch: a continuing task
    np.testing.assert_array_equal(constant(achieved, desired, {}), [False] * 4)
    assert not constant.rowwise and constant.warning is None
    with pytest.raises(ValueError, match=r"shape \(4, 1\).*shape \(4,\)"):
        BatchTerminated(lambda a, d, info: np.zeros((4, 1), bool))(achieved, desired, {})

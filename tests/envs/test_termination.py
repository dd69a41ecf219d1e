"""Which termination rule replay uses for a goal, found on a batch or from rollouts."""

from __future__ import annotations

import numpy as np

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


def test_detection_switches_to_success_then_back_when_an_episode_ends_otherwise():
    rule = rule_for(terminate_on_success=True)
    assert rule.mode == "detect" and rule.active == "stored"
    # Two episodes of horizon 4: one ends on success at step 2, one runs out unsuccessful.
    terminated = np.array([[0, 1, 0, 0], [0, 0, 0, 0]], bool)
    success = np.array([[0, 1, 1, 1], [0, 0, 0, 0]], np.float32)
    message = rule.observe(terminated, success, np.array([2, 4]))
    assert rule.active == "success" and "episodes end exactly on success" in message
    # An episode that ends without success: terminations are not (only) successes.
    message = rule.observe(np.array([[1, 0, 0, 0]], bool), np.zeros((1, 4)), np.array([1]))
    assert rule.active == "stored" and "do not end exactly on success" in message


def test_success_that_does_not_end_the_episode_means_a_continuing_goal():
    rule = rule_for()
    rule.observe(np.zeros((1, 4), bool), np.array([[0, 1, 1, 1]], np.float32), np.array([4]))
    assert rule.active == "stored"
    stored, relabeled = np.array([False, True]), np.array([True, False])
    goals = np.zeros((2, 1), np.float32)
    np.testing.assert_array_equal(rule(goals, goals, stored, relabeled), [False, True])

"""Learning tier: a GRU encoder remembers what the observation showed once. On FlippedLine
(benchmarks.memory_envs) the push direction is shown at the first step only; DDPG+HER with
encoder.kind=gru solves it, the memoryless encoder does not, at the same small budget."""

from __future__ import annotations

import pytest

from hindsight.config import TrainConfig, replace
from hindsight.policy import evaluate_run
from hindsight.training.runs import train


def flipped_line_success(kind: str, out: str) -> float:
    """1200 env steps (2 envs, T = 6, 10 updates per 12 steps), then 100 fresh episodes."""
    config = replace(
        TrainConfig(),
        {
            "env_id": "benchmarks.memory_envs:flipped_line",
            "horizon": 6,
            "algo": "ddpg",
            "seed": 0,
            "total_steps": 1200,
            "num_envs": 2,
            "cycles_per_epoch": 25,
            "updates_per_cycle": 10,
            "batch_size": 128,
            "eval_episodes": 10,
            "learner.hidden_sizes": [64, 64],
            "encoder.kind": kind,
            "encoder.burn_in": 3,
            "encoder.sequence_length": 3,
            "progress": "none",
            "out": out,
        },
    )
    train(config)
    return evaluate_run(out, episodes=100, seed=7).success_rate


@pytest.mark.learning
def test_ddpg_her_with_a_gru_solves_a_task_that_needs_memory(tmp_path):
    assert flipped_line_success("gru", str(tmp_path)) >= 0.9


@pytest.mark.learning
def test_without_memory_the_same_budget_learns_part_of_it_and_stays_far_from_solving_it(tmp_path):
    """The lower bound makes this a measurement rather than a failure anything could pass: the
    policy before any update reaches 0.12 (goals near the start), the trained one 0.63 (seed 0),
    the GRU 1.0. A learner that did not learn at all, or a run that crashed, falls below it."""
    assert 0.35 <= flipped_line_success("mlp", str(tmp_path)) <= 0.75

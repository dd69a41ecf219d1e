"""Learning tier: DQN+HER learns the paper's bit flipping; plain DQN does not (Figure 1)."""

from __future__ import annotations

import pytest

from hindsight.config import TrainConfig, replace
from hindsight.policy import evaluate_run
from hindsight.training.runs import train


def bitflip_config(n_bits: int, steps: int, strategy: str, out: str) -> TrainConfig:
    """16 envs, small batches and frequent evaluation: cheap enough for a test run."""
    return replace(
        TrainConfig(),
        {
            "env_id": "BitFlipping-v0",
            "env_kwargs": {"n_bits": n_bits},
            "algo": "dqn",
            "seed": 0,
            "total_steps": steps,
            "num_envs": 16,
            "batch_size": 128,
            "cycles_per_epoch": 5,
            "updates_per_cycle": 40,  # the schedule these budgets were measured with
            "eval_episodes": 16,
            "her.strategy": strategy,
            "learner.epsilon_decay_steps": 5000,
            "out": out,
        },
    )


def final_success(config: TrainConfig) -> float:
    """The trained policy on 100 fresh deterministic episodes, not the noisy per-epoch eval."""
    train(config)
    return evaluate_run(config.out, episodes=100, seed=777).success_rate


@pytest.mark.learning
def test_dqn_her_solves_ten_bits_within_8k_steps(tmp_path):
    assert final_success(bitflip_config(10, 8000, "future", str(tmp_path))) >= 0.9


@pytest.mark.learning
def test_her_beats_plain_dqn_on_twenty_bits_at_the_same_budget(tmp_path):
    her = final_success(bitflip_config(20, 15_000, "future", str(tmp_path / "her")))
    plain = final_success(bitflip_config(20, 15_000, "none", str(tmp_path / "dqn")))
    assert plain <= 0.1, plain  # 2^20 goals: random exploration almost never reaches one
    assert her - plain >= 0.6, (her, plain)

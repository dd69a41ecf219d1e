"""Learning tier: PPO alone and PPO+DDPG cooperation each learn a sparse 2-D reaching task
(tests.toy_envs.WidePointGoalEnv: success within 0.15 of a goal in [-0.6, 0.6]^2, T = 10),
judged on 100 fresh deterministic episodes against the same policy untrained."""

from __future__ import annotations

import pytest

from hindsight.config import TrainConfig, replace
from hindsight.policy import evaluate_run
from hindsight.training.parts import build_parts
from hindsight.training.runs import make_trainer

POINT = {
    "env_id": "tests.toy_envs:WidePointGoalEnv",
    "seed": 0,
    "cycles_per_epoch": 10,
    "eval_episodes": 20,
    "progress": "none",
    "ppo.hidden_sizes": [64, 64],
}


def untrained_and_trained(config: TrainConfig) -> tuple[float, float]:
    trainer = make_trainer(config, build_parts(config))
    before = trainer.evaluate(100).success_rate
    trainer.run()
    return before, evaluate_run(config.out, episodes=100, seed=777).success_rate


@pytest.mark.learning
def test_ppo_learns_sparse_point_reaching_in_6400_steps(tmp_path):
    fields = {"algo": "ppo", "num_envs": 8, "episodes_per_cycle": 2, "ppo.lr": 1e-3}
    config = replace(TrainConfig(), {**POINT, **fields, "total_steps": 6400, "out": str(tmp_path)})
    before, after = untrained_and_trained(config)
    assert before <= 0.3 and after >= 0.9, (before, after)


@pytest.mark.learning
@pytest.mark.parametrize("mode", ["v1", "v2"])
def test_coop_learns_sparse_point_reaching_in_2400_steps(tmp_path, mode):
    """DDPG+HER learns only from PPO's episodes; its actor is the run's policy."""
    fields = {
        "algo": "coop",
        "coop.mode": mode,
        "num_envs": 4,
        "updates_per_cycle": 20,
        "batch_size": 128,
        "ddpg.hidden_sizes": [64, 64],
    }
    config = replace(TrainConfig(), {**POINT, **fields, "total_steps": 2400, "out": str(tmp_path)})
    before, after = untrained_and_trained(config)
    assert before <= 0.3 and after >= 0.8, (before, after)

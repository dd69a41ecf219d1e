"""Learning tier: a crash penalty that compute_reward leaves out is named by the reward check,
and with the default reward.residual (detect: the difference put back once the check sees
the rewards differ) the learner stops crashing."""

from __future__ import annotations

import numpy as np
import pytest

from hindsight.config import TrainConfig, replace
from hindsight.policy import evaluate_run
from hindsight.training.runs import train


@pytest.mark.learning
def test_the_crash_penalty_is_named_and_with_the_default_residual_the_crash_avoided(
    tmp_path, capsys
):
    config = replace(
        TrainConfig(),
        {
            "env_id": "benchmarks.crash_env:CrashPointEnv",
            "seed": 0,
            "total_steps": 5000,
            "torch_threads": 1,
            "progress": "lines",
            "out": str(tmp_path),
        },
    )
    train(config)
    printed = capsys.readouterr().out
    check = [line for line in printed.splitlines() if line.startswith("reward check:")]
    assert len(check) == 1, printed
    assert "differs from compute_reward under the real goal" in check[0]
    assert "by -60" in check[0] and "terminal" in check[0]  # the penalty, on the crashes
    stats = evaluate_run(tmp_path, episodes=50, seed=777)
    crashed = float(np.mean(stats.lengths < 50))  # only a crash ends an episode early
    assert crashed <= 0.1, (crashed, stats.success_rate)

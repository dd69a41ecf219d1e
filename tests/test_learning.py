"""Learning tier: DDPG+HER must actually learn FetchReach on a small, fixed-seed budget."""

from __future__ import annotations

import numpy as np
import pytest

from hindsight.config import TrainConfig
from hindsight.policy import evaluate_run
from hindsight.train import train


@pytest.mark.learning
def test_ddpg_her_reaches_90_percent_on_fetch_reach_within_10k_steps(tmp_path):
    config = TrainConfig(
        env_id="FetchReach-v4",
        seed=1,
        total_steps=6000,
        num_envs=2,
        cycles_per_epoch=10,
        out=str(tmp_path),
    )
    result = train(config)
    assert result.env_steps <= 10_000
    # Judge the final policy on 50 fresh deterministic episodes, not the noisy 10-episode eval.
    stats = evaluate_run(tmp_path, episodes=50, seed=777)
    assert stats.success_rate >= 0.9, (
        stats.success_rate,
        [h["eval_success_rate"] for h in result.history],
    )
    assert np.all(stats.lengths == 50)

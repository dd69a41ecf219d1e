"""Learning tier: each continuous learner must learn FetchReach with HER on a small,
fixed-seed budget, judged on 50 fresh deterministic episodes (not the noisy 10-episode eval)."""

from __future__ import annotations

import numpy as np
import pytest

from hindsight.config import TrainConfig, replace
from hindsight.policy import evaluate_run
from hindsight.training.runs import train


@pytest.mark.learning
@pytest.mark.parametrize(("algo", "steps"), [("ddpg", 6000), ("td3", 3000), ("sac", 3000)])
def test_her_reaches_90_percent_on_fetch_reach_within_a_small_budget(tmp_path, algo, steps):
    config = TrainConfig(
        env_id="FetchReach-v4",
        algo=algo,
        seed=1,
        total_steps=steps,
        num_envs=2,
        cycles_per_epoch=10,
        updates_per_cycle=40,  # the paper's Fetch schedule, as these budgets were measured
        out=str(tmp_path),
        progress="none",
    )
    result = train(config)
    assert result.env_steps == steps  # trained its whole budget, not a cycle more
    stats = evaluate_run(tmp_path, episodes=50, seed=777)
    history = [h["eval_success_rate"] for h in result.history]
    assert stats.success_rate >= 0.9, (algo, stats.success_rate, history)
    assert np.all(stats.lengths == 50)


@pytest.mark.learning
def test_ddpg_with_an_ensemble_of_layer_norm_critics_reaches_90_percent_too(tmp_path):
    """learner.critics 3: the target is the min over a random pair of three critics and the
    actor climbs their mean; FetchReach within DDPG's budget of one critic."""
    config = replace(
        TrainConfig(
            env_id="FetchReach-v4",
            algo="ddpg",
            seed=1,
            total_steps=6000,
            num_envs=2,
            cycles_per_epoch=10,
            updates_per_cycle=40,
            out=str(tmp_path),
            progress="none",
        ),
        {"learner.critics": 3, "learner.layer_norm": True},
    )
    result = train(config)
    stats = evaluate_run(tmp_path, episodes=50, seed=777)
    history = [h["eval_success_rate"] for h in result.history]
    assert stats.success_rate >= 0.9, (stats.success_rate, history)


@pytest.mark.learning
def test_ddpg_learns_fetch_reach_with_an_actor_process_one_cycle_stale(tmp_path):
    """collect_mode process: episodes come from a second process acting with the snapshot of
    the previous cycle; learning must survive that staleness, and the lag is logged."""
    config = TrainConfig(
        env_id="FetchReach-v4",
        algo="ddpg",
        seed=1,
        total_steps=6000,
        num_envs=2,
        cycles_per_epoch=10,
        updates_per_cycle=40,  # the paper's Fetch schedule, as these budgets were measured
        collect_mode="process",
        out=str(tmp_path),
        progress="none",
    )
    result = train(config)
    stats = evaluate_run(tmp_path, episodes=50, seed=777)
    history = [h["eval_success_rate"] for h in result.history]
    assert stats.success_rate >= 0.9, (stats.success_rate, history)
    assert [h["policy_lag_cycles"] for h in result.history] == [1] * len(result.history)
    assert all(h["time_actor"] > 0 for h in result.history)

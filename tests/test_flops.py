"""The update-FLOP formula (benchmarks.flops) counts what torch's FLOP counter sees in one real
learner update, for DDPG (one critic or an ensemble), TD3, SAC, DQN and GCSL, and the trainer's
updates per env step."""

from __future__ import annotations

import json
from typing import cast

import numpy as np
import pytest
import torch
from torch.utils.flop_counter import FlopCounterMode

from benchmarks.common import train_config
from benchmarks.flops import EnvSizes, args_cost, main, update_cost, updates_per_env_step
from hindsight.algos.factory import build_learner
from hindsight.algos.kinds import OffPolicyLearner
from hindsight.config import TrainConfig, replace
from hindsight.types import GoalEnvInfo, TransitionBatch

FETCH = EnvSizes(obs_dim=25, goal_dim=3, action_dim=4, horizon=50)


def env_info(env: EnvSizes) -> GoalEnvInfo:
    a = env.action_dim
    return GoalEnvInfo(
        env.obs_dim, env.goal_dim, a, env.horizon, -np.ones(a), np.ones(a), env.discrete_actions
    )


def random_batch(
    n: int, env: EnvSizes, k: int = 1, reward_dim: int = 1, relabeled: float = 0.0
) -> TransitionBatch:
    """`k` > 1: lambda-return windows (next_observation [B, K, obs], discount [B, K]);
    `relabeled`: the share of rows flagged as relabeled (the first ones)."""
    rng = np.random.default_rng(0)
    next_shape = (n, env.obs_dim) if k == 1 else (n, k, env.obs_dim)
    action = (
        rng.integers(0, env.discrete_actions, (n, 1))
        if env.discrete_actions
        else rng.uniform(-1, 1, (n, env.action_dim))
    )
    return TransitionBatch(
        observation=rng.normal(size=(n, env.obs_dim)).astype(np.float32),
        goal=rng.normal(size=(n, env.goal_dim)).astype(np.float32),
        action=action.astype(np.float32),
        reward=-np.ones((n, reward_dim) if reward_dim > 1 else n, np.float32),
        next_observation=rng.normal(size=next_shape).astype(np.float32),
        discount=np.full((n, k) if k > 1 else n, 0.98, np.float32),
        terminated=np.zeros(n, bool),
        relabeled=np.arange(n) < round(relabeled * n),
    )


def measured_gflop(
    config: TrainConfig,
    env: EnvSizes,
    updates: int = 1,
    k: int = 1,
    reward_dim: int = 1,
    relabeled: float = 0.0,
) -> float:
    """Mean GFLOP per update that FlopCounterMode counts over `updates` real updates."""
    torch.manual_seed(0)
    learner = cast(OffPolicyLearner, build_learner(config, env_info(env), reward_dim=reward_dim))
    batch = random_batch(config.batch_size, env, k, reward_dim, relabeled)
    with FlopCounterMode(display=False) as counter:
        for _ in range(updates):
            learner.update(batch)
    return counter.get_total_flops() / updates / 1e9


def recipe(algo: str, hidden: tuple[int, ...], batch: int, **extra: object) -> TrainConfig:
    return replace(
        TrainConfig(env_id="FetchPush-v4", algo=algo),  # type: ignore[arg-type]
        # the fetch-push schedule: 40 updates per cycle, not the replay-ratio default
        {
            "batch_size": batch,
            "updates_per_cycle": 40,
            f"{algo}.hidden_sizes": list(hidden),
            **extra,
        },
    )


@pytest.mark.slow
@pytest.mark.parametrize(
    ("hidden", "batch", "extra"),
    [
        ((256, 256, 256), 1024, {}),
        ((128, 128, 128), 512, {}),
        ((64, 64, 64), 1024, {}),
        ((128, 128, 128), 256, {"learner.layer_norm": True}),
    ],
)
def test_ddpg_formula_matches_the_flop_counter(hidden, batch, extra):
    config = recipe("ddpg", hidden, batch, **extra)
    counted = update_cost(config, FETCH).gflop_per_update
    assert counted == pytest.approx(measured_gflop(config, FETCH), rel=0.02)


@pytest.mark.parametrize(
    ("critics", "subset", "extra", "k"),
    [
        (2, 2, {}, 1),
        (5, 2, {"learner.layer_norm": True}, 1),
        (4, 3, {"replay.n_step": 3, "replay.n_step_mode": "lambda"}, 3),
    ],
)
def test_a_critic_ensemble_counts_its_drawn_targets_and_every_member(critics, subset, extra, k):
    """The target runs the `subset` drawn target critics on each bootstrap point; the critic
    step and the actor's pass through the critics run all of them."""
    fields = {"learner.critics": critics, "learner.critic_subset": subset, **extra}
    config = recipe("ddpg", (64, 64), 128, **fields)
    counted = update_cost(config, FETCH).gflop_per_update
    assert counted == pytest.approx(measured_gflop(config, FETCH, k=k), rel=0.02)


def test_ddpg_3x256_batch_1024_is_the_measured_2_824_gflop():
    """The lead's FlopCounterMode figure on FetchPush sizes (obs 25, goal 3, action 4)."""
    cost = update_cost(recipe("ddpg", (256, 256, 256), 1024), FETCH)
    assert cost.gflop_per_update == pytest.approx(2.824, abs=0.001)


@pytest.mark.parametrize("delay", [1, 2])
def test_td3_formula_averages_the_delayed_actor_step(delay):
    config = recipe("td3", (128, 128), 256, **{"learner.policy_delay": delay})
    counted = update_cost(config, FETCH).gflop_per_update
    assert counted == pytest.approx(measured_gflop(config, FETCH, updates=2), rel=0.02)


def test_sac_formula_matches_the_flop_counter():
    config = recipe("sac", (128, 128, 128), 256)
    counted = update_cost(config, FETCH).gflop_per_update
    assert counted == pytest.approx(measured_gflop(config, FETCH), rel=0.02)


@pytest.mark.parametrize("double", [True, False])
def test_dqn_formula_matches_the_flop_counter(double):
    env = EnvSizes(obs_dim=8, goal_dim=8, action_dim=1, horizon=8, discrete_actions=8)
    config = replace(
        TrainConfig(env_id="FetchPush-v4", algo="dqn"),
        {"batch_size": 128, "learner.hidden_sizes": [256], "learner.double": double},
    )
    counted = update_cost(config, env).gflop_per_update
    assert counted == pytest.approx(measured_gflop(config, env), rel=0.02)


def test_lambda_returns_run_the_targets_on_every_bootstrap_point():
    config = recipe("ddpg", (64, 64), 128, **{"replay.n_step": 3, "replay.n_step_mode": "lambda"})
    counted = update_cost(config, FETCH).gflop_per_update
    assert counted == pytest.approx(measured_gflop(config, FETCH, k=3), rel=0.02)


def test_per_dimension_rewards_widen_the_critic_head():
    config = recipe("ddpg", (64, 64), 128, **{"replay.reward_mode": "per_dimension"})
    counted = update_cost(config, FETCH, reward_dim=3).gflop_per_update
    assert counted == pytest.approx(measured_gflop(config, FETCH, reward_dim=3), rel=0.02)


def test_updates_per_env_step_follow_the_cycle():
    """fetch-push: 40 updates per cycle of 8 envs x 1 episode x 50 steps."""
    config = replace(TrainConfig(), {"num_envs": 8, "updates_per_cycle": 40})
    assert updates_per_env_step(config, 50) == pytest.approx(0.1)
    longer = replace(config, {"episodes_per_cycle": 2})
    assert updates_per_env_step(longer, 50) == pytest.approx(0.05)


def test_workers_cancel_each_rank_updates_on_its_share_of_the_steps():
    one = replace(TrainConfig(), {"num_envs": 2, "updates_per_cycle": 40})
    four = replace(one, {"workers": 4})
    assert updates_per_env_step(four, 50) == updates_per_env_step(one, 50)


def test_without_a_count_per_cycle_the_replay_ratio_is_the_schedule():
    assert updates_per_env_step(TrainConfig(), 50) == TrainConfig().updates_per_step == 0.5
    config = replace(TrainConfig(), {"updates_per_step": 2.0, "num_envs": 8})
    assert updates_per_env_step(config, 300) == pytest.approx(2.0)


def test_gflop_per_env_step_is_the_product():
    cost = update_cost(recipe("ddpg", (256, 256, 256), 1024, num_envs=8), FETCH)
    assert cost.gflop_per_env_step == pytest.approx(cost.gflop_per_update * 0.1)


@pytest.mark.parametrize(("k", "cap"), [(4, 1.0), (4, 0.5), (1, 1.0)])
def test_gcsl_formula_counts_only_the_relabeled_rows(k, cap):
    """The sampler relabels k / (k + 1) of a batch (at most her_max_ratio), and GCSL fits only
    those rows: the formula's expected share, against a batch holding exactly that share."""
    config = recipe("gcsl", (128, 128, 128), 1000, **{"her.replay_k": k, "her.max_ratio": cap})
    share = min(k / (k + 1), cap)
    counted = update_cost(config, FETCH).gflop_per_update
    assert counted == pytest.approx(measured_gflop(config, FETCH, relabeled=share), rel=0.02)


def test_gcsl_fits_nothing_without_relabels():
    config = recipe("gcsl", (64, 64), 128, **{"her.strategy": "none"})
    assert update_cost(config, FETCH).gflop_per_update == 0.0
    assert measured_gflop(config, FETCH) == 0.0


def test_unsupported_learners_are_refused():
    with pytest.raises(ValueError, match="counted"):
        update_cost(replace(TrainConfig(), {"algo": "ppo"}), FETCH)


def test_the_command_reads_its_arguments_as_train_does(capsys):
    """`--algo gcsl` on the DDPG-tuned fetch-push preset: train leaves the preset's ddpg.* out,
    and so does the command, which counts the config train would run."""
    main(["--algo", "gcsl", "--set", "learner.hidden_sizes=[128,128,128]"])
    printed = json.loads(capsys.readouterr().out)
    config = train_config(["--preset", "fetch-push", "--algo", "gcsl"])
    config = replace(config, {"learner.hidden_sizes": [128, 128, 128]})
    assert config.batch_size == 1024  # the preset applied
    assert printed["gflop_per_env_step"] == pytest.approx(
        update_cost(config, FETCH).gflop_per_env_step, abs=1e-6
    )


def test_the_command_counts_a_named_env_with_its_own_sizes_and_the_defaults(capsys):
    """`--env` without a preset: the defaults train would run on that env, at the sizes the env
    reports at start-up, not the fetch-push preset at FetchPush's sizes."""
    env = ["--env", "benchmarks.point_env:PointGoalEnv", "--horizon", "50"]
    main(env)
    printed = json.loads(capsys.readouterr().out)
    config = train_config(env)
    assert config.batch_size == TrainConfig().batch_size and config.algo != "ddpg"
    cost = args_cost(tuple(env))
    assert cost is not None
    assert printed["gflop_per_env_step"] == pytest.approx(cost.gflop_per_env_step, abs=1e-6)
    main([])  # neither --preset nor --env: fetch-push at FetchPush's sizes
    assert json.loads(capsys.readouterr().out)["gflop_per_env_step"] == pytest.approx(0.074082)
    assert printed["gflop_per_env_step"] != pytest.approx(0.074082)

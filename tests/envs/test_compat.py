"""Every goal env trains as it is, or is refused at start-up with the message that names the
fix. One tiny task (tests/envs/synthetic.py) in each variant a user's env may come
in: reward convention, success key, termination rule, time limit, observation/goal spaces."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from hindsight.config import TrainConfig, replace
from hindsight.envs import EnvSpecError
from hindsight.training.parts import build_parts, startup_line
from hindsight.training.train import Trainer

ENTRY = "tests.envs.synthetic:LineGoalEnv"


def trainer(env_kwargs: dict[str, Any], out: str, steps: int = 3000, **fields: Any) -> Trainer:
    """DQN on the line task: a small net, 8 envs, 4 updates per cycle."""
    config = replace(
        TrainConfig(),
        {
            "env_id": ENTRY,
            "env_kwargs": env_kwargs,
            "algo": "dqn",
            "seed": 0,
            "total_steps": steps,
            "num_envs": 8,
            "batch_size": 64,
            "cycles_per_epoch": 25,
            "updates_per_cycle": 4,
            "eval_episodes": 8,
            "buffer_size": 20_000,
            "learner.hidden_sizes": [64],
            "learner.lr": 3e-3,
            "learner.epsilon_decay_steps": 1000,
            "progress": "none",
            "out": out,
            **fields,
        },
    )
    return Trainer(config, build_parts(config))


def trained_success(t: Trainer) -> tuple[float, float]:
    """(success of 100 deterministic episodes after training, best training success)."""
    history = t.run().history
    return t.evaluate(100).success_rate, max(h["train_success_rate"] for h in history)


ENDS = {"terminate_on_success": True}
SHORT = {"steps": 900}
"""Episodes that end on success are short: fewer env steps make as many updates."""

LEARNS: dict[str, tuple[dict[str, Any], dict[str, Any]]] = {
    # reward conventions (0/1 starts pessimistic, Q = 0, so it explores longer)
    "reward -1/0": ({}, {}),
    "reward 0/1": ({"reward": "binary"}, {"steps": 6000}),
    "reward shaped": ({"reward": "shaped"}, {}),
    # success sources
    "success key 'success'": ({"success_key": "success"}, {}),
    "no success key": ({"success_key": None}, {}),
    # termination rules
    "compute_terminated vectorised": ({"terminated_fn": "vector", **ENDS}, SHORT),
    "compute_terminated scalar": ({"terminated_fn": "scalar", **ENDS}, SHORT),
    "ends on success, detected": (ENDS, SHORT),
    "ends on success, declared": (ENDS, {**ENDS, **SHORT}),
    "crashes into cell 0": ({"crash_cell": 0, **ENDS}, SHORT),
    # time limits
    "horizon above the time limit": ({"time_limit": 6}, {"horizon": 12}),
    "no time limit, no termination": ({"time_limit": None}, {"horizon": 6}),
    # spaces, observations and goals alike (one-hot inputs learn a little slower)
    **{
        f"space {kind}": ({"obs": kind, "goal": kind}, {"steps": 4000})
        for kind in (
            "box64",
            "int",
            "grid",
            "discrete",
            "multidiscrete",
            "multibinary",
            "multibinary2d",
        )
    },
}

DECIDED: dict[str, dict[str, Any]] = {
    "reward -1/0": {"reward_range": (-1.0, 0.0), "success_reward": 0.0},
    "reward 0/1": {"reward_range": (0.0, 1.0), "success_reward": 1.0},
    "reward shaped": {"reward_range": None, "success_reward": None},
    "success key 'success'": {"success_source": "success"},
    "no success key": {"success_source": "reward"},
    "compute_terminated vectorised": {"termination": "env"},
    "compute_terminated scalar": {"termination": "env_rowwise"},
    "ends on success, detected": {"termination": "detect"},
    "ends on success, declared": {"termination": "success"},
    "horizon above the time limit": {"horizon": 12, "time_limit": 6},
    "no time limit, no termination": {"horizon": 6, "time_limit": None},
    "space grid": {"obs_dim": 6, "goal_dim": 6},
    "space discrete": {"obs_dim": 6, "goal_dim": 6},
    "space multidiscrete": {"obs_dim": 5, "goal_dim": 5},
    "space multibinary": {"obs_dim": 3, "goal_dim": 3},
}


@pytest.mark.learning
@pytest.mark.parametrize("variant", list(LEARNS))
def test_variant_learns_its_tiny_task(variant, tmp_path):
    env_kwargs, fields = LEARNS[variant]
    t = trainer(env_kwargs, str(tmp_path), **fields)
    for name, value in DECIDED.get(variant, {}).items():
        assert getattr(t.parts.env_info, name) == value, (name, startup_line(t.config, t.parts))
    success, train_success = trained_success(t)
    print(f"\n{variant}: eval success {success:.2f}; {startup_line(t.config, t.parts)}")
    assert success >= 0.9, (variant, success)
    assert train_success > 0.5  # training reads success too: never 0 for a missing key
    STORED.get(variant, lambda t: None)(t)


def episodes_end_at_the_time_limit_with_one_goal_each(t: Trainer) -> None:
    """Horizon 12 over a time limit of 6: no auto-reset step is stored."""
    s = t.parts.storage
    lengths = s.length[: s.size]
    assert lengths.max() == 6 and not s.terminated[: s.size].any()
    for row, n in enumerate(lengths):
        goals = s.desired_goal[row, :n]
        assert (goals == goals[0]).all()  # the goal never changes mid-episode


def episodes_are_cut_at_the_horizon_as_truncation(t: Trainer) -> None:
    s = t.parts.storage
    assert (s.length[: s.size] == 6).all() and not s.terminated[: s.size].any()


def relabeled_goals_terminate_when_reached(t: Trainer) -> None:
    """Every sampled row, relabeled or not, is terminal exactly when it reaches its goal (a
    scalar compute_terminated broadcast to the batch marked none of them)."""
    assert t.parts.termination.active in ("success", "env", "env_rowwise")  # detect has resolved
    batch = t.parts.sampler.sample(t.parts.storage, 512, np.random.default_rng(0))
    reached = t.parts.goal_env.compute_reward(batch.next_observation, batch.goal, {}) == 0.0
    np.testing.assert_array_equal(batch.terminated, reached)
    assert (batch.terminated & batch.relabeled).any()


STORED = {
    "horizon above the time limit": episodes_end_at_the_time_limit_with_one_goal_each,
    "no time limit, no termination": episodes_are_cut_at_the_horizon_as_truncation,
    "ends on success, detected": relabeled_goals_terminate_when_reached,
    "ends on success, declared": relabeled_goals_terminate_when_reached,
    "compute_terminated vectorised": relabeled_goals_terminate_when_reached,
    "compute_terminated scalar": relabeled_goals_terminate_when_reached,
}


@pytest.mark.parametrize(
    "rule",
    [
        ({"terminated_fn": "vector"}, "env"),
        ({}, "success"),  # no compute_terminated: detected from rollouts, crashes and all
    ],
)
def test_a_crash_ends_the_transition_for_every_goal_and_success_only_its_own(rule, tmp_path):
    """A relabeled transition is terminal when the env ended it for a reason other than
    success (a crash, cell 0), or when it reaches its new goal; the old rule dropped the
    crash's flag from every relabeled sample and bootstrapped through it."""
    env_kwargs, mode = rule
    env_kwargs = {"crash_cell": 0, "terminate_on_success": True, **env_kwargs}
    # Goals from anywhere in the episode: future goals of a crash step are its own cell.
    episode_goals: dict[str, Any] = {"her.strategy": "episode"}
    t = trainer(env_kwargs, str(tmp_path), **episode_goals)
    for _ in range(6):
        t.collect()
    assert t.parts.termination.active == mode
    batch = t.parts.sampler.sample(t.parts.storage, 4096, np.random.default_rng(0))
    next_cell = np.rint(batch.next_observation[:, 0])
    reached = t.parts.goal_env.compute_reward(batch.next_observation, batch.goal, {}) == 0.0
    crashed = next_cell == 0
    np.testing.assert_array_equal(batch.terminated, crashed | reached)
    assert (crashed & batch.relabeled & ~reached).any()  # the case the old rule got wrong
    assert (~crashed & batch.relabeled & reached).any()
    assert (~batch.terminated & batch.relabeled).any()
    np.testing.assert_array_equal(batch.discount == 0.0, batch.terminated)


def test_bit_flipping_with_a_horizon_above_its_limit_stores_no_auto_reset_step(tmp_path):
    """n = 4 at horizon 8: before the fix, 60 auto-reset steps were stored as real ones."""
    t = trainer({"n_bits": 4}, str(tmp_path), env_id="BitFlipping-v0", horizon=8)
    for _ in range(4):
        t.collect()
    s = t.parts.storage
    for row, n in enumerate(s.length[: s.size]):
        assert 1 <= n <= 4
        assert (s.desired_goal[row, :n] == s.desired_goal[row, 0]).all()


REFUSED: dict[str, tuple[dict[str, Any], dict[str, Any], str]] = {
    "shaped reward, no success key": (
        {"reward": "shaped", "success_key": None},
        {},
        "reports neither info['is_success'] nor info['success']",
    ),
    "declared terminate_on_success, shaped reward": (
        {"reward": "shaped"},
        {"terminate_on_success": True},
        "terminate_on_success needs to know when a relabeled goal is reached",
    ),
    "image observation": ({"obs": "image"}, {}, "image observations are not supported yet"),
    "image goal": ({"goal": "image"}, {}, "image observations are not supported yet"),
}


@pytest.mark.parametrize("variant", list(REFUSED))
def test_variant_is_refused_at_start_up_with_the_fix(variant, tmp_path):
    env_kwargs, fields, message = REFUSED[variant]
    with pytest.raises(EnvSpecError, match=message.replace("[", r"\[").replace("]", r"\]")):
        trainer(env_kwargs, str(tmp_path), **fields)


def test_a_declared_reward_range_sets_the_clip_and_is_reported(tmp_path):
    from hindsight.cli import build_parser, config_from_args

    args = ["train", "--env", ENTRY, "--algo", "dqn", "--reward-range", "[-2, 0]"]
    config = replace(config_from_args(build_parser().parse_args(args)), {"out": str(tmp_path)})
    parts = build_parts(config)
    assert parts.env_info.reward_range == (-2.0, 0.0)
    assert "reward range [-2, 0] (declared: reward_range)" in startup_line(config, parts)
    assert "TD-target clip [-12, 0]" in startup_line(config, parts)  # T = 6, gamma = 5/6


def test_the_start_up_line_suggests_only_fixes_the_tool_accepts(tmp_path):
    """A shaped reward without compute_terminated: the line named terminate_on_success, which
    is then refused for that very reward. Each fix it names now starts."""
    t = trainer({"reward": "shaped"}, str(tmp_path / "a"))
    line = startup_line(t.config, t.parts)
    assert "terminate_on_success" not in line
    assert "add a vectorised compute_terminated" in line
    assert "declare reward_range [low, high] to clip" in line
    declared = trainer({"reward": "shaped"}, str(tmp_path / "b"), reward_range=[-5, 0])
    assert declared.parts.env_info.reward_range == (-5.0, 0.0)
    fixed = trainer({"reward": "shaped", "terminated_fn": "vector"}, str(tmp_path / "c"))
    assert fixed.parts.env_info.termination == "env"


def test_goals_of_one_value_reach_an_env_that_reads_them_as_rows_of_one(tmp_path):
    """SB3's BitFlippingEnv(discrete_obs_space=True) is vectorised for goals [B, 1] and reads
    [B] as one row: it was refused as not vectorised. Both layouts are probed."""
    t = trainer({"goal": "discrete", "column_goals": True}, str(tmp_path), steps=4000)
    assert t.parts.env_info.goal_layout == "column"
    assert "passed as [B, 1]" in startup_line(t.config, t.parts)
    success, _ = trained_success(t)
    assert success >= 0.9
    rows = trainer({"goal": "discrete"}, str(tmp_path / "rows"))
    assert rows.parts.env_info.goal_layout == "rows"


def test_stable_baselines3_bit_flipping_with_discrete_observations_starts(tmp_path):
    pytest.importorskip("stable_baselines3")
    entry = "stable_baselines3.common.envs.bit_flipping_env:BitFlippingEnv"
    kwargs = {"n_bits": 4, "discrete_obs_space": True}
    t = trainer(kwargs, str(tmp_path), env_id=entry, horizon=4, steps=64)
    assert t.parts.env_info.goal_layout == "column" and t.parts.env_info.goal_dim == 16
    t.run()
    batch = t.parts.sampler.sample(t.parts.storage, 64, np.random.default_rng(0))
    assert batch.reward.shape == (64,) and set(np.unique(batch.reward)) <= {-1.0, 0.0}


@pytest.mark.learning
def test_a_long_horizon_env_learns_with_the_defaults(tmp_path):
    """T = 150 and 2 envs: a cycle is 300 env steps. The per-cycle schedule gave such a cycle
    40 updates (PointMaze, T = 300: 0.08 success at 30k steps); the replay ratio gives it 150.
    Nothing but the env, its horizon and the budget is set. This 6-cell task is easy enough
    that 40 per cycle learns it too (measured: 1.00); PointMaze in benchmarks.goal_envs shows
    the schedule's effect."""
    config = replace(
        TrainConfig(),
        {
            "env_id": ENTRY,
            "env_kwargs": {"time_limit": None},
            "horizon": 150,
            "total_steps": 6000,
            "progress": "none",
            "out": str(tmp_path),
        },
    )
    t = Trainer(config, build_parts(config))
    success, _ = trained_success(t)
    line = startup_line(t.config, t.parts)
    print(f"\nlong horizon: eval success {success:.2f}; {line}")
    assert t.config.algo == "dqn" and t.counters.updates == 3000  # 0.5 per env step
    assert success >= 0.9, success

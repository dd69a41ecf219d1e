"""Every goal env trains as it is, or is refused at start-up with the message that names the
fix (issue 10). One tiny task (tests/envs/synthetic.py) in each variant a user's env may come
in: reward convention, success key, termination rule, time limit, observation/goal spaces."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from hindsight.config import TrainConfig, replace
from hindsight.envs import EnvSpecError
from hindsight.train import Trainer

ENTRY = "tests.envs.synthetic:LineGoalEnv"


def trainer(env_kwargs: dict[str, Any], out: str, steps: int = 2400, **fields: Any) -> Trainer:
    """DQN on the line task: small net, 8 envs, an update every 5 env steps per env."""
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
            "updates_per_cycle": 8,
            "eval_episodes": 8,
            "buffer_size": 20_000,
            "dqn.hidden_sizes": [64],
            "dqn.epsilon_decay_steps": 1000,
            "progress": "none",
            "out": out,
            **fields,
        },
    )
    return Trainer(config)


def trained_success(t: Trainer) -> tuple[float, float]:
    """(success of 100 deterministic episodes after training, best training success)."""
    history = t.run().history
    return t.evaluate(100).success_rate, max(h["train_success_rate"] for h in history)


LEARNS = {
    # reward conventions
    "reward -1/0": ({}, {}),
    "reward 0/1": ({"reward": "binary"}, {}),
    "reward shaped": ({"reward": "shaped"}, {}),
    # success sources
    "success key 'success'": ({"success_key": "success"}, {}),
    "no success key": ({"success_key": None}, {}),
    # termination rules
    "compute_terminated vectorised": ({"terminated_fn": "vector", "terminate_on_success": True}, {}),
    "compute_terminated scalar": ({"terminated_fn": "scalar", "terminate_on_success": True}, {}),
    "ends on success, detected": ({"terminate_on_success": True}, {}),
    "ends on success, declared": ({"terminate_on_success": True}, {"terminate_on_success": True}),
    # time limits
    "horizon above the time limit": ({"time_limit": 6}, {"horizon": 12}),
    "no time limit, no termination": ({"time_limit": None}, {"horizon": 6}),
    # spaces, observations and goals alike
    **{
        f"space {kind}": ({"obs": kind, "goal": kind}, {})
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

DECIDED = {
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
        assert getattr(t.env_info, name) == value, (name, t.env_info.describe())
    success, train_success = trained_success(t)
    print(f"\n{variant}: eval success {success:.2f}; {t.startup_line()}")
    assert success >= 0.9, (variant, success)
    assert train_success > 0.5  # training reads success too: never 0 for a missing key


REFUSED = {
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

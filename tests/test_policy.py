"""A loaded policy acts on the env's own observations, encoded as training encoded them."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import hindsight
from hindsight.config import TrainConfig, replace
from hindsight.envs import FlatGoalEnv
from hindsight.policy import Policy
from hindsight.runio.video import record_video
from hindsight.training.runs import train
from tests.envs.synthetic import LineGoalEnv

ENTRY = "tests.envs.synthetic:LineGoalEnv"
KINDS = [("grid", "discrete"), ("multidiscrete", "multibinary2d")]
"""Observation and goal spaces that training converts: Box (2, 3) float64 flattened, Discrete
one-hot; MultiDiscrete one-hot per component, MultiBinary (2, 3) flattened."""


def trained(tmp_path, obs: str, goal: str):
    kwargs: dict[str, Any] = {"obs": obs, "goal": goal}
    config = replace(
        TrainConfig(),
        {"env_id": ENTRY, "env_kwargs": kwargs, "algo": "dqn", "total_steps": 48,
         "num_envs": 2, "cycles_per_epoch": 2, "updates_per_cycle": 2, "batch_size": 16,
         "eval_episodes": 1, "learner.hidden_sizes": [16], "progress": "none",
         "out": str(tmp_path)},
    )  # fmt: skip
    train(config)
    return hindsight.load(tmp_path), LineGoalEnv(**kwargs)


@pytest.mark.slow
@pytest.mark.parametrize(("obs", "goal"), KINDS)
def test_act_takes_the_env_s_raw_observation_and_encodes_it_as_training_did(tmp_path, obs, goal):
    policy, env = trained(tmp_path, obs, goal)
    flat_env = FlatGoalEnv(env)
    raw = [env.reset(seed=s)[0] for s in range(8)]
    flat = [flat_env.encode(o) for o in raw]
    greedy = policy.actor.act(
        np.stack([f["observation"] for f in flat]), np.stack([f["desired_goal"] for f in flat])
    ).reshape(-1)
    single = [policy.act(o) for o in raw]
    assert all(np.ndim(a) == 0 for a in single)  # one Discrete action per observation
    np.testing.assert_array_equal(single, greedy)
    batch = {key: np.stack([o[key] for o in raw]) for key in raw[0]}  # [B, *space.shape]
    np.testing.assert_array_equal(policy.act(batch), greedy)
    env.reset(seed=0)
    env.step(policy.act(raw[0]))  # the env takes the action as it is


@pytest.mark.slow
def test_a_wrongly_shaped_observation_is_refused_naming_the_env_s_space(tmp_path):
    policy, env = trained(tmp_path, "grid", "discrete")
    obs, _ = env.reset(seed=0)
    with pytest.raises(ValueError, match=r"obs\['observation'\] has shape \(6,\) but the env's"):
        policy.act({**obs, "observation": obs["observation"].reshape(-1)})


@pytest.mark.slow
def test_a_video_of_a_converted_space_env_steps_it_with_raw_observations(tmp_path):
    policy, _ = trained(tmp_path / "run", "grid", "discrete")
    path, frames = record_video(hindsight.load(tmp_path / "run"), tmp_path / "line.gif", episodes=1)
    assert path.exists() and frames == policy.env_info.horizon + 1


@pytest.mark.slow
def test_a_checkpoint_without_recorded_spaces_takes_flat_observations_and_says_so(tmp_path):
    policy, env = trained(tmp_path, "grid", "discrete")
    legacy = Policy(policy.config, dataclasses.replace(policy.env_info, entry_spaces=None),
                    policy.actor)  # fmt: skip
    obs, _ = env.reset(seed=0)
    assert legacy.act(FlatGoalEnv(env).encode(obs)) == policy.act(obs)
    with pytest.raises(ValueError, match="predates recorded observation spaces"):
        legacy.act(obs)


def test_act_on_a_flat_array_or_a_dict_without_the_goal_says_what_it_takes():
    policy = hindsight.load(Path(__file__).parent / "fixtures" / "saved_runs" / "dqn-bitflip")
    with pytest.raises(TypeError, match="takes the env's observation dict.*ndarray of shape"):
        policy.act(np.zeros(policy.env_info.obs_dim))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="no 'desired_goal' entry"):
        policy.act({"observation": np.zeros(policy.env_info.obs_dim)})

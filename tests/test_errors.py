"""Bad input gets an error that names the problem and the fix."""

from __future__ import annotations

import typing
from dataclasses import replace as replace_info

import pytest

from hindsight.algos.factory import build_learner
from hindsight.algos.learner import RecordsTDErrors
from hindsight.config import (
    ALGOS,
    DDPGConfig,
    HerConfig,
    SACConfig,
    TD3Config,
    TrainConfig,
    replace,
)
from hindsight.config.checks import ConfigError
from hindsight.envs import EnvSpecError, inspect_goal_env, make_env
from hindsight.runio.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from tests.helpers import BOX_INFO


@pytest.mark.parametrize(
    ("entry", "message"),
    [
        ("tests.toy_envs:FlatObsEnv", "needs a Dict space"),
        ("tests.toy_envs:MissingGoalKeyEnv", "lack the key\\(s\\) achieved_goal"),
        ("tests.toy_envs:ScalarRewardEnv", "vectorised"),
        ("tests.toy_envs:NoRewardEnv", "no compute_reward"),
    ],
)
def test_envs_that_cannot_be_goal_envs_are_rejected_at_start_up(entry, message):
    with pytest.raises(EnvSpecError, match=message):
        inspect_goal_env(make_env(entry))


def test_plain_gymnasium_env_is_rejected_with_the_adapter_hint():
    with pytest.raises(EnvSpecError, match="goal adapter"):
        inspect_goal_env(make_env("CartPole-v1"))


def test_a_user_goal_env_is_accepted():
    info = inspect_goal_env(make_env("tests.toy_envs:PointGoalEnv"))
    assert (info.obs_dim, info.goal_dim, info.action_dim, info.horizon) == (2, 2, 2, 10)


def test_unknown_env_ids_and_entry_points_say_what_to_give():
    with pytest.raises(ValueError, match="not registered"):
        make_env("NoSuchEnv-v9")
    with pytest.raises(ValueError, match="has no env class and registers no env id 'Nope'"):
        make_env("tests.toy_envs:Nope")
    with pytest.raises(ValueError, match="cannot import 'no_such_pkg'"):
        make_env("no_such_pkg:Env")


def test_unknown_strategy_lists_the_choices():
    with pytest.raises(ConfigError, match="future, final, episode, random, none"):
        TrainConfig(her=HerConfig(strategy=typing.cast(typing.Any, "futur")))


def test_negative_replay_k_is_rejected():
    with pytest.raises(ConfigError, match="replay_k must be >= 0"):
        TrainConfig(her=HerConfig(replay_k=-1))


def test_unknown_algo_is_rejected():
    with pytest.raises(ConfigError, match="unknown algo 'a2c'"):
        TrainConfig(algo=typing.cast(typing.Any, "a2c"))


def test_overrides_reject_unknown_keys_and_wrong_types():
    with pytest.raises(ConfigError, match="unknown config key 'learner.polyakk'"):
        replace(TrainConfig(algo="ddpg"), {"learner.polyakk": 0.9})
    with pytest.raises(ConfigError, match="batch_size must be of type int"):
        replace(TrainConfig(), {"batch_size": "big"})
    assert replace(TrainConfig(algo="ddpg"), {"learner.tau": 0.1}).learner == DDPGConfig(tau=0.1)
    with pytest.raises(ConfigError, match="renamed: set learner.tau = 1 - polyak"):
        replace(TrainConfig(algo="ddpg"), {"ddpg.polyak": 0.9})


def test_missing_checkpoint_names_the_path(tmp_path):
    with pytest.raises(CheckpointError, match=str(tmp_path / "checkpoint.pt")):
        load_checkpoint(tmp_path)


def test_corrupt_checkpoint_names_the_file(tmp_path):
    path = tmp_path / "checkpoint.pt"
    save_checkpoint(path, {"counters": {"epoch": 1}})
    path.write_bytes(path.read_bytes()[:40])
    with pytest.raises(CheckpointError, match="corrupt"):
        load_checkpoint(path)


def test_foreign_file_is_not_a_checkpoint(tmp_path):
    import torch

    torch.save({"weights": torch.zeros(1)}, tmp_path / "checkpoint.pt")
    with pytest.raises(CheckpointError, match="not a hindsight checkpoint"):
        load_checkpoint(tmp_path)


def test_a_run_carries_its_own_learners_section_only_and_old_keys_name_it():
    with pytest.raises(ConfigError, match="ddpg.clip_target names the ddpg section.*algo td3"):
        replace(TrainConfig(), {"algo": "td3", "ddpg.clip_target": False})
    config = replace(TrainConfig(), {"algo": "td3", "td3.clip_target": False})
    assert config.learner == TD3Config(clip_target=False)
    assert "ddpg" not in config.to_dict() and "td3" not in config.to_dict()
    assert replace(config, {"algo": "sac"}).learner == SACConfig()  # another learner: its own


def test_enum_fields_name_their_choices_however_the_config_is_made():
    with pytest.raises(
        ConfigError, match="unknown vector_mode 'threads': choose one of sync, async"
    ):
        TrainConfig(vector_mode=typing.cast(typing.Any, "threads"))
    with pytest.raises(ConfigError, match="unknown progress 'fancy'"):
        replace(TrainConfig(), {"progress": "fancy"})


@pytest.mark.parametrize("algo", [a for a in ALGOS if a != "auto"])
def test_prioritized_replay_is_refused_at_start_up_for_learners_without_td_errors(algo):
    """Prioritised replay sets new priorities from the learner's TD errors after each update;
    a learner without them (gcsl, ppo, coop) would crash at the first update instead."""
    info = replace_info(BOX_INFO, discrete_actions=4) if algo == "dqn" else BOX_INFO
    learner = build_learner(TrainConfig(algo=algo), info)
    prioritized = {"algo": algo, "replay.prioritized": True}
    if isinstance(learner, RecordsTDErrors):
        assert replace(TrainConfig(), prioritized).replay.prioritized
    else:
        with pytest.raises(ConfigError, match=f"with algo {algo}: .* reports per-sample TD err"):
            replace(TrainConfig(), prioritized)

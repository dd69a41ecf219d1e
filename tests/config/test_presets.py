"""Every packaged preset is a valid config: known keys, right types, values in range."""

from __future__ import annotations

import argparse
from functools import cache

import pytest

from hindsight.cli import build_parser, config_from_args
from hindsight.config import DDPGConfig, PPOConfig, SACConfig, TrainConfig, presets, replace
from hindsight.config.build import flatten
from hindsight.config.checks import ConfigError
from hindsight.config.learners import LEARNERS


@pytest.mark.parametrize("name", sorted(presets.available()))
def test_every_preset_loads_as_a_valid_config(name):
    fields = presets.load(name)
    config = replace(TrainConfig(), flatten(fields))
    assert presets.available()[name], "each preset describes itself in one line"
    for key, value in flatten(fields).items():
        node = config
        for part in key.split("."):
            node = node[part] if isinstance(node, dict) else getattr(node, part)
        assert node == (tuple(value) if isinstance(value, list) else value), key


def test_the_list_of_presets_covers_the_paper_tasks():
    assert {"fetch-reach", "fetch-push", "bitflip", "baselines"} <= set(presets.available())


@cache
def parser() -> argparse.ArgumentParser:
    return build_parser()  # once: it reads every field's docstring


def config_of(*argv: str) -> TrainConfig:
    return config_from_args(parser().parse_args(["train", *argv]))


@pytest.mark.parametrize("algo", ["td3", "sac", "gcsl"])
def test_a_preset_tuned_for_ddpg_gives_its_learner_fields_to_another_algo(algo):
    """fetch-push's [learner] sets hidden_sizes, which td3, sac and gcsl have too."""
    config = config_of("--preset", "fetch-push", "--algo", algo)
    assert config.algo == algo
    assert config.learner == LEARNERS[algo].config(hidden_sizes=(128, 128, 128))
    assert config.replay.n_step == 3 and config.replay.movement_share == 0.5  # still the preset


def test_a_preset_learner_field_the_other_algo_lacks_is_refused_naming_its_fields():
    with pytest.raises(ConfigError, match="'learner.layer_norm': algo td3's learner has"):
        config_of("--preset", "fetch-push-fa", "--algo", "td3")


def test_an_on_policy_algo_refuses_the_presets_actor_process_and_random_start_until_told():
    ppo = ("--preset", "fetch-push", "--algo", "ppo")
    with pytest.raises(ConfigError, match="exploration.random_steps > 0 is not supported"):
        config_of(*ppo, "--collect-mode", "sync")
    no_random_start = ("--set", "exploration.random_steps=0")
    with pytest.raises(ConfigError, match="collect_mode process is not supported"):
        config_of(*ppo, *no_random_start)
    config = config_of(*ppo, *no_random_start, "--collect-mode", "sync")
    assert config.learner == PPOConfig(hidden_sizes=(128, 128, 128))


def test_the_preset_learner_values_stay_under_its_own_algo():
    assert config_of("--preset", "fetch-push").learner == DDPGConfig(hidden_sizes=(128, 128, 128))


def test_fetch_reach_keeps_the_baselines_nets_it_was_measured_with():
    """SAC's default width is 3x128; the fetch-reach preset pins 3x256, and a run without a
    preset takes the default."""
    assert config_of("--preset", "fetch-reach").learner == SACConfig(hidden_sizes=(256, 256, 256))
    assert config_of("--algo", "sac").learner == SACConfig()
    assert SACConfig().hidden_sizes == (128, 128, 128)


def test_fetch_pickandplace_is_the_standard_env_and_its_grasp_variant_the_papers_aid():
    """The report seeds on the standard env trained with the grasp preset of the time less its
    grasp starts, its collection in an actor process and one torch thread: that config is
    `fetch-pickandplace` now; the grasp starts keep their own preset."""
    standard = config_of("--preset", "fetch-pickandplace")
    grasp = config_of("--preset", "fetch-pickandplace-grasp")
    assert standard.env_id == grasp.env_id == "FetchPickAndPlace-v4"
    assert standard.grasp_start == 0.0 and grasp.grasp_start == 0.5
    assert (standard.collect_mode, standard.torch_threads) == ("process", 1)
    report = ("--set", "grasp_start=0", "--set", "collect_mode=process", "--set", "torch_threads=1")
    assert config_of("--preset", "fetch-pickandplace-grasp", *report) == standard


def test_a_key_of_the_earlier_learner_sections_names_the_runs_own_learner():
    config = config_of("--preset", "fetch-push", "--set", "ddpg.tau=0.1")
    assert config.learner == DDPGConfig(hidden_sizes=(128, 128, 128), tau=0.1)
    with pytest.raises(ConfigError, match="ddpg.tau names the ddpg section"):
        config_of("--preset", "fetch-push", "--algo", "td3", "--set", "ddpg.tau=0.1")


PUSH = {
    "env_id": "FetchPush-v4",
    "algo": "ddpg",
    "num_envs": 8,
    "batch_size": 1024,
    "updates_per_cycle": 40,
    "cycles_per_epoch": 10,
}
"""The fetch-push recipe's core, which the variants below repeated when each was whole."""
WHOLE = {
    "fetch-pickandplace-grasp": {
        **PUSH,
        "env_id": "FetchPickAndPlace-v4",
        "torch_threads": 2,
        "grasp_start": 0.5,
        "total_steps": 600000,
        "learner.hidden_sizes": [128, 128, 128],
        "replay.n_step": 3,
        "replay.movement_share": 0.5,
    },
    "fetch-slide": {
        **PUSH,
        "env_id": "FetchSlide-v4",
        "torch_threads": 2,
        "total_steps": 2000000,
        "learner.hidden_sizes": [128, 128, 128],
        "replay.n_step": 3,
        "replay.movement_share": 0.5,
    },
    "fetch-push-3x256": {**PUSH, "torch_threads": 2, "total_steps": 800000},
    "fetch-push-fa": {
        **PUSH,
        "batch_size": 512,
        "updates_per_cycle": 80,
        "torch_threads": 2,
        "total_steps": 250000,
        "her.actual_share": 0.5,
        "learner.layer_norm": True,
        "learner.tau": 0.2,
    },
}
"""The variants' fields as they were written out in full, before they extended fetch-push."""


@pytest.mark.parametrize("name", sorted(WHOLE))
def test_a_preset_that_extends_another_is_the_config_it_was_when_written_out(name):
    assert replace(TrainConfig(), flatten(presets.load(name))) == replace(
        TrainConfig(), WHOLE[name]
    )


@pytest.mark.parametrize("name", sorted(WHOLE))
def test_a_variant_file_holds_only_what_differs_from_the_preset_it_extends(name):
    own = flatten(presets.written(name))
    base = flatten(presets.load(own.pop("extends")))
    own.pop("description")
    assert own and all(base.get(key) != value for key, value in own.items())


def test_own_fields_replace_the_extended_ones_and_tables_merge_field_by_field():
    base = {"total_steps": 1, "ddpg": {"tau": 0.1, "hidden_sizes": [8]}, "env_kwargs": {"a": 1}}
    own = {"total_steps": 2, "ddpg": {"tau": 0.2}, "env_kwargs": {"b": 2}}
    assert presets.merged(base, own) == {
        "total_steps": 2,
        "ddpg": {"tau": 0.2, "hidden_sizes": [8]},
        "env_kwargs": {"b": 2},  # the env's own arguments: replaced whole
    }

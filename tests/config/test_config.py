"""The run configuration has one home: each field's allowed values sit beside it as Annotated
metadata, one validator (`config_checks.check_fields`) reads them for every section, and the
rules that relate fields are named functions in the same module."""

from __future__ import annotations

import ast
import dataclasses
import math
import typing
from pathlib import Path

import pytest

from hindsight.config import (
    DDPGConfig,
    DQNConfig,
    GCSLConfig,
    PPOConfig,
    SACConfig,
    TD3Config,
    TrainConfig,
    replace,
    with_overrides,
)
from hindsight.config import checks as config_checks
from hindsight.config import fields as config_fields
from hindsight.config.build import field_docs
from hindsight.config.checks import ConfigError, field_specs
from hindsight.config.fields import Discount, Range, resolve_discount

HINTS = typing.get_type_hints(TrainConfig)
SECTIONS: dict[str, type] = {
    name: typing.cast(type, hint) for name, hint in HINTS.items() if dataclasses.is_dataclass(hint)
}
"""Every section of a TrainConfig, by its key prefix (ddpg, replay, ...)."""
ALL = [("", TrainConfig), *SECTIONS.items()]
NUMERIC_RULES = (Range, Discount, config_fields.Widths, config_fields.Pair)


def is_numeric(base: object) -> bool:
    if typing.get_origin(base) is tuple:
        base = typing.get_args(base)[0]
    return base in (int, float)


@pytest.mark.parametrize(("prefix", "cls"), ALL, ids=[p or "top" for p, _ in ALL])
def test_every_number_and_free_string_of_every_section_declares_what_it_may_hold(prefix, cls):
    for spec in field_specs(cls):
        key = f"{prefix}.{spec.name}".lstrip(".")
        if is_numeric(spec.base):
            assert any(isinstance(r, NUMERIC_RULES) for r in spec.rules), f"{key} has no range"
        elif spec.base is str:
            assert spec.rules, f"{key} is a free string without a rule"
        ranges = [r for r in spec.rules if isinstance(r, Range)]
        if spec.nullable and ranges:
            assert all(r.none for r in ranges), f"{key} may be null but its range says not why"


def out_of_range(rule: Range, base: type) -> float:
    """A value just past the first bound the range declares."""
    step = 1 if base is int else 0.5
    if rule.gt is not None:
        return rule.gt
    if rule.ge is not None:
        return rule.ge - step
    if rule.lt is not None:
        return rule.lt
    assert rule.le is not None
    return rule.le + step


def bounded_fields() -> list[tuple[str, type, str, float]]:
    cases = []
    for prefix, cls in ALL:
        for spec in field_specs(cls):
            for rule in spec.rules:
                rule = config_fields.DISCOUNT_RANGE if isinstance(rule, Discount) else rule
                if isinstance(rule, Range) and (rule.gt, rule.ge, rule.lt, rule.le) != (None,) * 4:
                    cases.append((prefix, cls, spec.name, out_of_range(rule, spec.base)))
    return cases


@pytest.mark.parametrize(
    ("prefix", "cls", "name", "bad"),
    bounded_fields(),
    ids=[f"{p or 'top'}.{n}" for p, _, n, _ in bounded_fields()],
)
def test_the_one_validator_refuses_a_value_past_each_declared_bound(prefix, cls, name, bad):
    key = f"{prefix}.{name}".lstrip(".")
    with pytest.raises(ConfigError, match=rf"^{key} must be .*\(got {bad!r}\)"):
        cls(**{name: bad})


def test_ranges_read_as_the_interval_they_allow():
    assert Range(gt=0, le=1).describe() == "in (0, 1]"
    assert Range(ge=-5, le=2).describe() == "in [-5, 2]"
    assert Range(ge=0, le=1, what="a probability").describe() == "a probability in [0, 1]"
    assert (
        Range(gt=0, unit="seconds", none="no limit").describe() == "> 0 seconds or null (no limit)"
    )
    assert Range(ge=0, note="0: never").describe() == ">= 0 (0: never)"
    assert Range(gt=0, le=1).allows(1.0) and not Range(gt=0, le=1).allows(0.0)


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("learner.lr", -1, r"learner.lr must be > 0 \(got -1.0\)"),
        ("learner.gamma", 2, r"learner.gamma must be in \(0, 1\] or null \(1 - 1/horizon\)"),
        ("learner.noise_eps", -0.1, "learner.noise_eps must be >= 0"),
        ("learner.random_eps", 1.5, r"learner.random_eps must be a probability in \[0, 1\]"),
        ("learner.hidden_sizes", [0], "learner.hidden_sizes must be positive layer widths"),
        ("learner.clip_target", False, "'learner.clip_target': algo gcsl's learner has"),
        ("learner.lr", math.nan, "learner.lr must be a finite number"),
    ],
)
def test_the_gcsl_section_is_validated_like_every_other(key, value, message):
    with pytest.raises(ConfigError, match=message):
        replace(TrainConfig(algo="gcsl"), {key: value})


def test_gamma_has_one_rule_and_one_docstring():
    assert resolve_discount(None, 50) == pytest.approx(0.98)
    assert resolve_discount(0.9, 50) == 0.9
    plain = "Discount; None resolves to 1 - 1/horizon."
    for cls in (DQNConfig, TD3Config, SACConfig, PPOConfig):
        assert field_docs(cls)["gamma"] == plain == Discount().doc
    assert (
        field_docs(DDPGConfig)["gamma"]
        == "Discount; None resolves to 1 - 1/horizon (0.98 for T = 50)."
    )
    assert field_docs(GCSLConfig)["gamma"].startswith("Only the discount")  # its own words
    source = Path(config_checks.__file__).with_name("__init__.py").read_text()
    assert "1 - 1/horizon" not in source and "1.0 / horizon" not in source


@pytest.mark.parametrize("replay", [{"n_step": 3}, {"prioritized": True}, {"fresh_frac": 0.5}])
def test_gru_sequences_refuse_the_replay_options_they_cannot_honour(replay):
    overrides = {"encoder.kind": "gru", **{f"replay.{k}": v for k, v in replay.items()}}
    with pytest.raises(ConfigError, match="drop replay.n_step, replay.prioritized"):
        replace(TrainConfig(algo="ddpg"), overrides)


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"algo": "sac", "exploration.kind": "ou"}, "exploration.kind=ou is not supported with"),
        ({"algo": "td3", "exploration.kind": "noisy"}, "an actor of noisy layers \\(ddpg\\)"),
        (
            {"algo": "ddpg", "replay.reward_mode": "per_dimension", "reward.kind": "shaped"},
            "per_dimension replaces the reward",
        ),
        ({"algo": "coop", "workers": 2}, "workers > 1 is not supported with algo coop"),
        (
            {"algo": "ppo", "replay.reward_mode": "per_dimension"},
            "replay.reward_mode per_dimension is not supported with algo ppo",
        ),
    ],
)
def test_combinations_the_run_cannot_honour_are_refused_when_the_config_is_built(
    overrides, message
):
    with pytest.raises(ConfigError, match=message):
        replace(TrainConfig(), overrides)


def test_algo_auto_defers_the_algo_rules_until_the_env_decides():
    config = replace(TrainConfig(), {"exploration.kind": "ou"})  # algo auto: not decided yet
    with pytest.raises(ConfigError, match="exploration.kind=ou is not supported with algo sac"):
        dataclasses.replace(config, algo="sac")  # what resolve_defaults does for Box actions


def test_the_config_modules_import_in_one_direction():
    """config (the package's __init__) imports build, checks, learners, migrate and fields;
    build imports checks, which imports fields ; the
    learner registry imports checks and fields, migrate the registry and checks; fields
    imports nothing of the package (not even for annotations): no cycle among them."""

    def package_imports(module: str) -> set[str]:
        path = Path(config_checks.__file__).with_name(f"{module}.py")
        found = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("hindsight"):
                found.add(node.module or "")
            elif isinstance(node, ast.Import):
                found.update(a.name for a in node.names if a.name.startswith("hindsight"))
        return found

    assert package_imports("fields") == set()
    assert package_imports("checks") == {"hindsight.config.fields"}
    assert package_imports("learners") == {
        "hindsight.config",  # its checks, and TrainConfig under TYPE_CHECKING
        "hindsight.config.fields",
    }
    assert package_imports("migrate") == {
        "hindsight.config.build",
        "hindsight.config.checks",
        "hindsight.config.learners",
    }
    assert package_imports("build") == {"hindsight.config.checks"}


def test_the_cap_on_hers_share_is_in_the_her_section_and_the_earlier_key_names_it():
    assert replace(TrainConfig(), {"replay.her_max_ratio": 0.5}).her.max_ratio == 0.5
    earlier = TrainConfig().to_dict()
    earlier["replay"] = {**earlier["replay"], "her_max_ratio": 0.25}
    del earlier["her"]["max_ratio"]
    assert with_overrides(earlier, {}).her.max_ratio == 0.25

"""Two learner kinds, each a protocol, and the capabilities each learner declares: a config
that asks for one its learner lacks is refused in one line when it is built, or, for algo
auto, when the run is built."""

from __future__ import annotations

import ast
import copy
import dataclasses
import inspect
import textwrap
from typing import cast

import numpy as np
import pytest

from hindsight.algos.factory import build_learner, replay_learner, rollout_learner
from hindsight.algos.kinds import CAPABILITIES, Capability, OffPolicyLearner, OnPolicyLearner
from hindsight.cli import main
from hindsight.config import (
    Algo,
    EncoderConfig,
    ExplorationConfig,
    ReplayConfig,
    TrainConfig,
    replace,
)
from hindsight.config.checks import ConfigError
from hindsight.config.learners import check_capabilities
from hindsight.training import parts
from hindsight.training.parts import build_parts
from tests.helpers import BOX_INFO, random_batch

DISCRETE_INFO = dataclasses.replace(
    BOX_INFO, action_dim=1, action_low=np.zeros(1), action_high=np.full(1, 2.0), discrete_actions=3
)
OFF_POLICY = ("ddpg", "td3", "sac", "dqn", "gcsl")


def built(algo: str):
    """The learner `algo` builds, small (coop: DDPG and PPO of one shape)."""
    sections = ("ddpg", "ppo") if algo == "coop" else (algo,)
    config = replace(
        TrainConfig(algo=cast(Algo, algo)), {f"{s}.hidden_sizes": [8] for s in sections}
    )
    return build_learner(config, DISCRETE_INFO if algo == "dqn" else BOX_INFO)


def unchecked(config: TrainConfig, **fields) -> TrainConfig:
    """`config` with `fields` set behind the config checks' back: whether or not those refuse
    the combination, building the run must."""
    config = copy.copy(config)
    for name, value in fields.items():
        object.__setattr__(config, name, value)
    return config


@pytest.mark.parametrize("algo", OFF_POLICY)
def test_every_off_policy_learner_satisfies_the_off_policy_protocol_and_has_no_learn(algo):
    learner = built(algo)
    assert learner.kind == "off_policy" and isinstance(learner, OffPolicyLearner)
    assert not isinstance(learner, OnPolicyLearner) and not hasattr(learner, "learn")
    assert replay_learner(learner) is learner


def test_ppo_satisfies_the_on_policy_protocol_and_has_no_update_nor_targets():
    ppo = built("ppo")
    assert ppo.kind == "on_policy" and isinstance(ppo, OnPolicyLearner)
    assert not hasattr(ppo, "update") and not hasattr(ppo, "targets")
    assert rollout_learner(ppo) is ppo


def test_coop_pairs_one_learner_of_each_kind_and_is_neither_itself():
    pair = built("coop")
    assert pair.kind == "coop"
    assert isinstance(pair.ddpg, OffPolicyLearner) and isinstance(pair.ppo, OnPolicyLearner)
    assert replay_learner(pair) is pair.ddpg and rollout_learner(pair) is pair.ppo
    assert not hasattr(pair, "update") and not hasattr(pair, "learn")


def _does_nothing(function: object) -> bool:
    """The body is a docstring, `pass` or `...` only, or raises at once."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(function)))  # type: ignore[arg-type]
    body = tree.body[0].body  # type: ignore[attr-defined]
    if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
        body = body[1:]
    idle = (ast.Pass, ast.Raise)
    return not body or all(
        isinstance(s, idle) or (isinstance(s, ast.Expr) and isinstance(s.value, ast.Constant))
        for s in body
    )


@pytest.mark.parametrize("algo", sorted(CAPABILITIES))
def test_no_learner_has_a_method_that_does_nothing_or_only_raises(algo):
    cls = type(built(algo))
    for klass in cls.__mro__:
        if not klass.__module__.startswith("hindsight."):
            continue
        for name, member in vars(klass).items():
            if inspect.isfunction(member):
                assert not _does_nothing(member), f"{klass.__name__}.{name} does nothing"


def test_the_trainer_moves_the_targets_of_ddpg_and_dqn_and_no_others():
    moved_by_trainer = {algo: built(algo).targets is not None for algo in OFF_POLICY}
    assert moved_by_trainer == {
        "ddpg": True,
        "dqn": True,
        "td3": False,  # after each delayed actor step, inside update
        "sac": False,  # after every step, inside update
        "gcsl": False,  # supervised: no targets
    }


@pytest.mark.parametrize("algo", OFF_POLICY)
def test_a_learner_declares_td_errors_exactly_when_a_weighted_update_reports_them(algo, rng):
    learner = built(algo)
    batch = random_batch(rng, 16)
    if algo == "dqn":
        batch = dataclasses.replace(batch, action=rng.integers(0, 3, (16, 1)).astype(np.float32))
    batch.relabeled[:] = True  # GCSL fits relabeled rows only
    learner.update(dataclasses.replace(batch, weight=np.ones(16, np.float32)))
    declares = Capability.TD_ERRORS in learner.capabilities
    assert declares == hasattr(learner, "td_errors")
    if declares:
        assert learner.td_errors().shape == (16,)


@pytest.mark.parametrize("algo", ["gcsl", "ppo", "coop"])
def test_a_learner_without_td_errors_is_refused_prioritised_replay_at_start_up(algo):
    config = unchecked(TrainConfig(), algo=algo, replay=ReplayConfig(prioritized=True))
    with pytest.raises(ConfigError) as refused:
        check_capabilities(config)
    assert str(refused.value) == (
        f"replay.prioritized is not supported with algo {algo}: it needs a learner that reports "
        "per-sample TD errors (ddpg, td3, sac, dqn); drop replay.prioritized or choose one of "
        "those algos"
    )


class Checked(Exception):
    """Raised by the spy standing in for `check_capabilities`."""


def test_building_a_run_checks_the_learners_capabilities_before_any_network(monkeypatch):
    def spy(config: TrainConfig) -> None:
        assert config.algo == "sac"  # algo auto, decided for this Box env
        raise Checked

    def no_learner(*args, **kwargs):
        raise AssertionError("a learner was built before its capabilities were checked")

    monkeypatch.setattr(parts, "check_capabilities", spy)
    monkeypatch.setattr(parts, "build_learner", no_learner)
    env = {"env_id": "tests.toy_envs:WidePointGoalEnv", "progress": "none"}
    with pytest.raises(Checked):
        build_parts(replace(TrainConfig(), {**env, "algo": "auto"}))


def run_cli(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, list[str]]:
    status = main(argv)
    return status, capsys.readouterr().err.splitlines()


def test_gcsl_with_prioritised_replay_is_refused_in_one_line_before_training(capsys, tmp_path):
    out = tmp_path / "run"
    argv = ["train", "--env", "BitFlipping-v0", "--env-kwargs", '{"n_bits": 4}', "--algo", "gcsl"]
    status, err = run_cli([*argv, "--set", "replay.prioritized=true", "--out", str(out)], capsys)
    assert status == 2 and len(err) == 1, err
    assert err[0].startswith("hindsight: error: replay.prioritized ") and "gcsl" in err[0]
    assert err[0].endswith("drop replay.prioritized or choose one of those algos")
    assert not out.exists()


@pytest.mark.parametrize(
    ("algo", "override", "refusal"),
    [
        ("ppo", {"encoder": EncoderConfig(stack=2)}, "encoder.stack > 1 is not supported with "
         "algo ppo: it needs a learner that reads stacked observations in its updates (ddpg, "
         "td3, sac, dqn, gcsl); drop encoder.stack"),
        ("coop", {"encoder": EncoderConfig(stack=2)}, "encoder.stack > 1 is not supported with "
         "algo coop"),
        ("sac", {"exploration": ExplorationConfig(kind="ou")}, "exploration.kind=ou is not "
         "supported with algo sac: it needs a learner that adds the chosen noise to a "
         "deterministic actor (ddpg, td3); drop exploration.kind"),
        ("td3", {"exploration": ExplorationConfig(kind="noisy")}, "exploration.kind=noisy is "
         "not supported with algo td3: it needs a learner that has an actor of noisy layers "
         "(ddpg); drop"),
    ],
)  # fmt: skip
def test_an_option_the_learner_does_not_declare_is_refused_naming_the_algos_that_do(
    algo, override, refusal
):
    config = unchecked(TrainConfig(), algo=algo, **override)
    with pytest.raises(ConfigError, match=refusal.replace("(", r"\(").replace(")", r"\)")):
        check_capabilities(config)


def test_a_learner_without_sequence_input_is_refused_a_gru_even_past_the_config_checks():
    config = replace(TrainConfig(), {"algo": "ddpg", "encoder.kind": "gru"})
    check_capabilities(config)  # DDPG trains a GRU through its critic
    with pytest.raises(ConfigError, match="encoder.kind=gru is not supported with algo sac"):
        check_capabilities(unchecked(config, algo="sac"))


def test_what_every_learner_declares_is_all_it_can_be_asked_for():
    for algo, declared in CAPABILITIES.items():
        assert type(built(algo)).capabilities is declared  # each class carries its algo's entry
    for algo in ("ddpg", "td3"):
        for kind in ("gaussian", "ou"):
            check_capabilities(replace(TrainConfig(), {"algo": algo, "exploration.kind": kind}))
    check_capabilities(replace(TrainConfig(), {"algo": "ddpg", "exploration.kind": "noisy"}))
    for algo in OFF_POLICY:
        check_capabilities(replace(TrainConfig(), {"algo": algo, "encoder.stack": 3}))


def test_the_command_line_refuses_ou_noise_for_the_learner_auto_picks_in_one_line(capsys, tmp_path):
    out = tmp_path / "run"
    argv = ["train", "--env", "tests.toy_envs:WidePointGoalEnv", "--algo", "auto"]  # -> sac
    status, err = run_cli([*argv, "--set", "exploration.kind=ou", "--out", str(out)], capsys)
    assert status == 2 and len(err) == 1, err
    assert err[0].startswith("hindsight: error: exploration.kind=ou ") and "sac" in err[0]
    assert "drop exploration.kind" in err[0]
    assert not out.exists()

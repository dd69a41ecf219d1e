"""The update schedule: a replay ratio per env step unless a preset fixes updates per cycle,
and the env-dependent defaults (learner, epoch) that start-up decides and names."""

from __future__ import annotations

import pytest

from hindsight.config import TrainConfig, presets, replace
from hindsight.config.build import flatten
from hindsight.config.checks import ConfigError
from hindsight.training.parts import build_parts, startup_line
from hindsight.training.train import Trainer

LINE = "tests.envs.synthetic:LineGoalEnv"


def trainer(tmp_path, **fields) -> Trainer:
    config = replace(TrainConfig(), {"env_id": LINE, "progress": "none", "out": str(tmp_path)})
    config = replace(config, fields)
    return Trainer(config, build_parts(config))


def test_the_replay_ratio_makes_updates_per_env_step_whatever_the_episode_length(tmp_path):
    """Episodes that end on success are short: a cycle of them makes as few updates as they
    have steps (the paper's 40 per cycle made 8,800 updates in 5k steps of PandaReach)."""
    t = trainer(tmp_path, updates_per_step=0.3)
    # 2.1, 2.2, 2.3 owed: 2 each, fractions carried; 0.3 owed; 0.3 + 3.6 = 3.9 owed: 3.
    assert [t.updates_due(steps) for steps in (7, 7, 7, 0, 12)] == [2, 2, 2, 0, 3]
    assert t.counters.update_credit == pytest.approx(0.9)
    run = trainer(tmp_path / "run", updates_per_step=0.25, total_steps=480).run()
    assert run.env_steps == 480 and run.history[-1]["updates"] == 120


def test_updates_per_cycle_keeps_the_papers_fixed_schedule(tmp_path):
    t = trainer(tmp_path, updates_per_cycle=40)
    assert [t.updates_due(steps) for steps in (3, 100, 0)] == [40, 40, 40]
    assert "40 updates per cycle (updates_per_cycle)" in startup_line(t.config, t.parts)


def test_auto_picks_dqn_for_discrete_and_sac_for_box_actions_and_says_why(tmp_path):
    discrete = trainer(tmp_path / "d")
    assert discrete.config.algo == "dqn"
    line = startup_line(discrete.config, discrete.parts)
    assert "defaults: learner dqn (algo auto: Discrete actions)" in line
    assert "0.5 updates per env step (replay ratio" in line
    box = trainer(tmp_path / "b", env_id="tests.toy_envs:PointGoalEnv")
    assert box.config.algo == "sac" and "learner sac (algo auto: Box actions" in startup_line(
        box.config, box.parts
    )
    # The resolved config is the run's: config.json says sac, so resume never decides again.
    assert '"algo": "sac"' in box.config.to_json()


def test_auto_epochs_last_about_two_thousand_env_steps_on_any_horizon(tmp_path):
    unlimited = {"time_limit": None}
    assert trainer(tmp_path / "a", horizon=50, env_kwargs=unlimited).config.cycles_per_epoch == 20
    assert trainer(tmp_path / "b", horizon=300, env_kwargs=unlimited).config.cycles_per_epoch == 3
    assert trainer(tmp_path / "c", cycles_per_epoch=7).config.cycles_per_epoch == 7


def test_the_epoch_line_counts_its_cycles_in_the_plural_only_above_one(tmp_path):
    unlimited = {"time_limit": None}
    one = trainer(tmp_path / "a", horizon=1000, env_kwargs=unlimited)
    line = startup_line(one.config, one.parts)
    assert "1 cycle per epoch (2,000 env steps if episodes last the horizon" in line
    three = trainer(tmp_path / "b", horizon=300, env_kwargs=unlimited)
    assert "3 cycles per epoch (1,800 env steps" in startup_line(three.config, three.parts)


def test_the_first_epoch_states_its_env_steps_as_measured_when_episodes_end_early(tmp_path):
    t = trainer(tmp_path, horizon=50, env_kwargs={"time_limit": None})  # 20 cycles of 2 x 50
    assert t.epoch_steps_note(2_000, cycles=20) is None
    note = t.epoch_steps_note(320, cycles=20)
    assert note == (
        "epoch 1 took 320 env steps, not 2,000: its 40 episodes ended early (mean length 8.0 "
        "of horizon 50)"
    )
    assert t.epoch_steps_note(500, cycles=5) is None  # the budget ended it after 5 cycles


def test_options_of_a_learner_auto_did_not_choose_are_refused_with_the_fix(tmp_path):
    with pytest.raises(ConfigError, match=r"learner.tau set but algo is auto.*give --algo"):
        trainer(tmp_path, **{"learner.tau": 0.1})


@pytest.mark.parametrize("name", sorted(presets.available()))
def test_every_preset_fixes_its_learner_schedule_and_epoch_so_no_auto_default_applies(name):
    """The tuned recipes keep the schedule they were measured with."""
    fields = flatten(presets.load(name))
    assert {"algo", "updates_per_cycle", "cycles_per_epoch"} <= set(fields), name
    assert replace(TrainConfig(), fields).algo != "auto"

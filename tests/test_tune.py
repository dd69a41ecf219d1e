"""`hindsight tune`: an Optuna search whose study lives in SQLite, so a stopped search resumes
and no finished trial runs again, and whose pruner applies the stop rule fixed before it."""

from __future__ import annotations

import json
from pathlib import Path

import optuna
import pytest

from hindsight import cli, tune

TOY = [
    "--preset",
    "bitflip",
    "--steps",
    "100",
    "--param",
    "learner.lr=float:1e-4:1e-2:log",
    "--set",
    'env_kwargs={"n_bits":5}',
    "--set",
    "num_envs=2",
    "--set",
    "cycles_per_epoch=2",
    "--set",
    "updates_per_cycle=4",
    "--set",
    "batch_size=16",
    "--set",
    "eval_episodes=4",
    "--set",
    "buffer_size=2000",
]
"""Trials of 100 steps of 5-bit flipping, an eval every 20 steps: a few seconds each."""


def search(tmp_path: Path, *extra: str) -> int:
    return cli.main(["tune", *TOY, "--out", str(tmp_path / "tune"), *extra])


def study(tmp_path: Path) -> optuna.Study:
    return optuna.load_study(study_name="tune", storage=f"sqlite:///{tmp_path / 'tune/study.db'}")


def test_params_parse_as_ranges_and_choices():
    assert tune.parse_param("ddpg.tau=float:0.01:0.1:log") == tune.Param(
        "ddpg.tau", "float", 0.01, 0.1, log=True
    )
    assert tune.parse_param("replay.n_step=int:1:5").kind == "int"
    assert tune.parse_param("ddpg.layer_norm=choice:true,false").choices == ("true", "false")
    for bad in (
        "tau",
        "tau=float:1",
        "tau=float:2:1",
        "tau=float:0:1:log",
        "k=choice:a",
        "k=x:1:2",
    ):
        with pytest.raises(tune.TuneError, match="--param takes"):
            tune.parse_param(bad)


def test_the_stop_rule_looks_at_the_second_half_of_its_steps_only():
    rule = (100, 0.2)
    assert not tune.hopeless({20: 0.0, 60: 0.1}, rule)  # not yet at 100 steps
    assert tune.hopeless({20: 0.9, 60: 0.1, 100: 0.2}, rule)  # 0.9 came before step 50
    assert not tune.hopeless({20: 0.0, 60: 0.3, 100: 0.1}, rule)  # 0.3 after step 50
    assert not tune.hopeless({20: 0.0, 100: 0.0}, None)


def test_the_pruner_prunes_a_trial_by_the_rule_on_its_reported_curve():
    pruner = tune.stop_rule_pruner((100, 0.2))
    hopeless = optuna.trial.create_trial(
        state=optuna.trial.TrialState.RUNNING, intermediate_values={60: 0.1, 100: 0.2}
    )
    learning = optuna.trial.create_trial(
        state=optuna.trial.TrialState.RUNNING, intermediate_values={60: 0.5, 100: 0.2}
    )
    study = optuna.create_study()
    assert pruner.prune(study, hopeless) and not pruner.prune(study, learning)


def test_a_search_with_other_settings_is_refused_on_an_existing_study(tmp_path, capsys):
    path = tmp_path / "tune" / "study.db"
    args = cli.build_parser().parse_args(["tune", *TOY, "--out", str(tmp_path / "tune")])
    tune.open_study(tune.Search(args), path)
    assert search(tmp_path, "--trials", "0", "--stop-below", "60:0.5") == 2
    assert "was created with" in capsys.readouterr().err


@pytest.mark.slow
def test_a_stopped_search_resumes_from_its_sqlite_file_and_reruns_no_finished_trial(tmp_path):
    assert search(tmp_path, "--trials", "2") == 0
    first = {n: (tmp_path / f"tune/trial_{n}/s0/progress.csv").read_text() for n in (0, 1)}
    assert search(tmp_path, "--trials", "3") == 0
    trials = study(tmp_path).trials
    assert [t.state.name for t in trials] == ["COMPLETE"] * 3
    assert sorted(p.name for p in (tmp_path / "tune").glob("trial_*")) == [
        "trial_0",
        "trial_1",
        "trial_2",
    ]
    for n, text in first.items():  # the finished trials' runs were not touched
        assert (tmp_path / f"tune/trial_{n}/s0/progress.csv").read_text() == text
    best = json.loads((tmp_path / "tune/best.json").read_text())
    assert best["score"] == max(t.value for t in trials if t.value is not None)
    assert best["set"][0].startswith("learner.lr=")


@pytest.mark.slow
def test_the_pruner_stops_a_trial_by_the_stated_rule(tmp_path, capsys):
    # No eval can be above 1.0, so the rule stops every trial once it has passed 40 steps,
    # long before its budget of 20,000.
    rule = ["--stop-below", "40:1.0", "--steps", "20000"]
    assert search(tmp_path, "--trials", "1", *rule) == 0
    (trial,) = study(tmp_path).trials
    assert trial.state.name == "PRUNED"
    assert 40 <= max(trial.intermediate_values) < 20_000
    rows = (tmp_path / "tune/trial_0/s0/progress.csv").read_text().splitlines()
    assert int(rows[-1].split(",")[0]) < 20_000  # its training was stopped
    out = capsys.readouterr().out
    assert "pruned at" in out and "no trial has completed: 1 pruned by the stop rule" in out


@pytest.mark.slow
def test_an_interrupted_trial_is_tried_again_with_the_same_settings(tmp_path):
    path = tmp_path / "tune" / "study.db"
    args = cli.build_parser().parse_args(["tune", *TOY, "--out", str(tmp_path / "tune")])
    opened = tune.open_study(tune.Search(args), path)
    lr = optuna.distributions.FloatDistribution(1e-4, 1e-2, log=True)
    opened.add_trial(
        optuna.trial.create_trial(
            state=optuna.trial.TrialState.FAIL,
            params={"learner.lr": 0.00321},
            distributions={"learner.lr": lr},
        )
    )
    assert search(tmp_path, "--trials", "1") == 0
    done = [t for t in study(tmp_path).trials if t.state.name == "COMPLETE"]
    assert [t.params["learner.lr"] for t in done] == [pytest.approx(0.00321)]


def test_a_grid_tries_each_combination_once_and_stops_there(tmp_path, capsys):
    grid = ["--param", "learner.lr=choice:0.001,0.003", "--param", "replay.n_step=choice:1,2"]
    toy = [a for a in TOY if a != "learner.lr=float:1e-4:1e-2:log" and a != "--param"]
    code = cli.main(
        ["tune", *toy, *grid, "--grid", "--trials", "9", "--out", str(tmp_path / "tune")]
    )
    assert code == 0
    tried = sorted(tuple(sorted(t.params.items())) for t in study(tmp_path).trials)
    assert tried == [
        (("learner.lr", lr), ("replay.n_step", n)) for lr in ("0.001", "0.003") for n in ("1", "2")
    ]


def test_a_grid_of_ranges_is_refused_in_one_line(tmp_path, capsys):
    assert search(tmp_path, "--grid") == 2
    assert "--grid tries every combination of choices" in capsys.readouterr().err


def test_a_search_without_optuna_names_the_extra_to_install(tmp_path, capsys, monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "optuna" else real(name, *a)
    )
    assert search(tmp_path) == 2
    assert "pip install 'hindsight-rl[tune]'" in capsys.readouterr().err


def test_a_grid_process_leaves_a_combination_another_has_begun(tmp_path):
    grid = ["--param", "learner.lr=choice:0.001,0.003", "--grid"]
    toy = [a for a in TOY if a != "learner.lr=float:1e-4:1e-2:log" and a != "--param"]
    args = cli.build_parser().parse_args(["tune", *toy, *grid, "--out", str(tmp_path / "tune")])
    other = tune.open_study(tune.Search(args), tmp_path / "tune/study.db")
    other.ask()  # a second process has begun one combination and is still training it
    assert cli.main(["tune", *toy, *grid, "--out", str(tmp_path / "tune")]) == 0
    states = sorted(t.state.name for t in study(tmp_path).trials)
    assert states == ["COMPLETE", "RUNNING"]

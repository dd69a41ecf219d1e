"""Runs saved by an earlier version still evaluate and resume.

tests/fixtures/saved_runs holds three tiny runs written by the version before the learner
section was one per run (every run then carried seven learner sections): DDPG on
FetchReach (with its replay storage), DQN on bit flipping and PPO on FetchReach. They are
never regenerated; a change that breaks a user's saved runs breaks these tests.
"""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import pytest

from hindsight.cli import main
from hindsight.config import migrate
from hindsight.policy import evaluate_run

SAVED = Path(__file__).resolve().parent / "fixtures" / "saved_runs"
RUNS = sorted(p.name for p in SAVED.iterdir() if p.is_dir())

pytestmark = pytest.mark.slow  # each resumes a run: a few seconds


def copy_of(name: str, tmp_path: Path) -> Path:
    run = tmp_path / name
    shutil.copytree(SAVED / name, run)
    return run


def test_the_three_saved_runs_are_there():
    assert RUNS == ["ddpg-fetchreach", "dqn-bitflip", "ppo-fetchreach"]


@pytest.mark.parametrize("name", RUNS)
def test_a_saved_run_evaluates_with_one_note(name, tmp_path, capsys):
    migrate._said.clear()  # the note is said once per process
    stats = evaluate_run(copy_of(name, tmp_path), episodes=2, seed=0)
    assert len(stats.lengths) == 2 and 0.0 <= stats.success_rate <= 1.0
    notes = [line for line in capsys.readouterr().err.splitlines() if line.startswith("note:")]
    assert len(notes) == 1 and "earlier shape" in notes[0], notes


@pytest.mark.parametrize("name", RUNS)
def test_a_saved_run_resumes_and_trains_on(name, tmp_path):
    run = copy_of(name, tmp_path)
    with (run / "progress.csv").open() as f:
        before = list(csv.DictReader(f))
    steps = int(before[-1]["env_steps"])
    code = main(["train", "--resume", str(run), "--total-steps", str(2 * steps)])
    assert code == 0
    with (run / "progress.csv").open() as f:
        after = list(csv.DictReader(f))
    assert len(after) > len(before) and int(after[-1]["env_steps"]) >= 2 * steps
    saved = json.loads((run / "config.json").read_text())
    assert saved["learner"] and not set(migrate.EARLIER_SECTIONS) & set(saved)


def test_a_saved_ddpg_run_resumes_with_an_earlier_kind_of_key(tmp_path):
    run = copy_of("ddpg-fetchreach", tmp_path)
    assert main(["train", "--resume", str(run), "--total-steps", "200"]) == 0
    assert (
        main(["train", "--resume", str(run), "--total-steps", "300", "--set", "ddpg.tau=0.1"]) == 0
    )
    assert main(["train", "--resume", str(run), "--set", "ddpg.tau=0.2"]) == 2  # not its tau


def test_a_ddpg_run_saves_only_the_sections_it_reads(tmp_path):
    run = tmp_path / "run"
    argv = [
        "train",
        "--env",
        "tests.toy_envs:PointGoalEnv",
        "--algo",
        "ddpg",
        "--total-steps",
        "20",
    ]
    assert (
        main([*argv, "--num-envs", "1", "--out", str(run), "--set", "learner.hidden_sizes=[8]"])
        == 0
    )
    saved = json.loads((run / "config.json").read_text())
    sections = {key for key, value in saved.items() if isinstance(value, dict)} - {"env_kwargs"}
    assert sections == {
        "her",
        "normalizer",
        "learner",
        "reward",
        "replay",
        "exploration",
        "encoder",
    }
    assert saved["learner"]["hidden_sizes"] == [8] and "action_l2" in saved["learner"]

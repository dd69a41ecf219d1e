"""Runs saved by an earlier version still evaluate and resume.

tests/fixtures/saved_runs holds three tiny runs written by the version before the learner
section was one per run (every run then carried seven learner sections): DDPG on
FetchReach (with its replay storage), DQN on bit flipping and PPO on FetchReach. They are
never regenerated; a change that breaks a user's saved runs breaks these tests.
"""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

import pytest

from hindsight.cli import main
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
def test_a_saved_run_evaluates(name, tmp_path):
    stats = evaluate_run(copy_of(name, tmp_path), episodes=2, seed=0)
    assert len(stats.lengths) == 2 and 0.0 <= stats.success_rate <= 1.0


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

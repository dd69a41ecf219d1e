"""The command line as a user runs it: tiny budgets, real subprocesses."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

from hindsight.policy import evaluate_run

pytestmark = pytest.mark.slow  # every test runs `python -m hindsight` in a subprocess

TINY = ["--set", "cycles_per_epoch=2", "--set", "updates_per_cycle=5", "--set", "eval_episodes=2"]


def hindsight(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "hindsight", *args], capture_output=True, text=True, timeout=300
    )


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("run")
    proc = hindsight(
        "train",
        "--env",
        "FetchReach-v4",
        "--algo",
        "ddpg",
        "--strategy",
        "future",
        "--replay-k",
        "4",
        "--total-steps",
        "400",
        "--seed",
        "3",
        "--num-envs",
        "2",
        "--out",
        str(out),
        *TINY,
    )
    assert proc.returncode == 0, proc.stderr
    return out


def test_train_writes_config_progress_checkpoint_and_curve(tiny_run):
    for name in ("config.json", "progress.csv", "checkpoint.pt", "learning_curve.png"):
        assert (tiny_run / name).stat().st_size > 0, name
    config = json.loads((tiny_run / "config.json").read_text())
    assert config["seed"] == 3 and config["her"]["replay_k"] == 4.0
    assert config["cycles_per_epoch"] == 2
    with open(tiny_run / "progress.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2
    for column in ("env_steps", "wall_seconds", "epoch", "eval_success_rate", "eval_return"):
        assert column in rows[0]
    assert [int(r["env_steps"]) for r in rows] == [200, 400]


def test_eval_reloads_the_checkpoint_and_prints_json(tiny_run):
    """The figures printed are those of the saved policy on the same seeded episodes, as
    `evaluate_run` measures them in this process."""
    proc = hindsight("eval", str(tiny_run), "--episodes", "4", "--seed", "5", "--json")
    assert proc.returncode == 0, proc.stderr
    figures = json.loads(proc.stdout.strip().splitlines()[-1])
    stats = evaluate_run(tiny_run, episodes=4, seed=5)
    assert figures == pytest.approx(
        {
            "episodes": 4,
            "success_rate": stats.success_rate,
            "mean_return": stats.mean_return,
            "mean_length": float(stats.lengths.mean()),
        }
    )
    assert figures["success_rate"] * 4 in (0, 1, 2, 3, 4)  # a share of the 4 episodes


def test_eval_of_a_missing_run_fails_clearly(tmp_path):
    proc = hindsight("eval", str(tmp_path / "nothing"))
    assert proc.returncode == 2
    assert "no checkpoint at" in proc.stderr and "Traceback" not in proc.stderr


def test_bad_flags_exit_with_a_message_not_a_traceback(tmp_path):
    proc = hindsight("train", "--strategy", "bogus", "--out", str(tmp_path))
    assert proc.returncode == 2
    assert "unknown strategy 'bogus'" in proc.stderr and "Traceback" not in proc.stderr
    proc = hindsight("train", "--replay-k", "-2", "--out", str(tmp_path))
    assert proc.returncode == 2 and "replay_k must be >= 0" in proc.stderr


def test_progress_output_is_plain_lines_when_not_a_terminal(tiny_run):
    proc = hindsight(
        "train",
        "--env",
        "FetchReach-v4",
        "--total-steps",
        "200",
        "--out",
        str(tiny_run.parent / "plain"),
        *TINY,
    )
    assert proc.returncode == 0, proc.stderr
    assert "\r" not in proc.stdout and "\x1b" not in proc.stdout
    epoch_lines = [line for line in proc.stdout.splitlines() if line.startswith("epoch")]
    assert len(epoch_lines) == 1 and "success" in epoch_lines[0]


def test_set_rejects_unknown_keys_and_wrong_types(tmp_path):
    proc = hindsight(
        "train", "--algo", "ddpg", "--set", "learner.polyakk=0.9", "--out", str(tmp_path)
    )
    assert proc.returncode == 2 and "unknown config key 'learner.polyakk'" in proc.stderr
    proc = hindsight("train", "--set", "batch_size=big", "--out", str(tmp_path))
    assert proc.returncode == 2 and "batch_size must be of type int" in proc.stderr


def test_presets_are_listed_with_one_line_each():
    proc = hindsight("presets")
    assert proc.returncode == 0
    names = [line.split()[0] for line in proc.stdout.splitlines()]
    assert {"fetch-reach", "fetch-push"} <= set(names)


def test_plot_overlays_runs(tiny_run, tmp_path):
    out = tmp_path / "curves.png"
    proc = hindsight("plot", str(tiny_run), str(tiny_run), "-o", str(out))
    assert proc.returncode == 0, proc.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("suffix", [".gif", ".mp4"])
def test_video_renders_the_trained_policy(tiny_run, tmp_path, suffix):
    out = tmp_path / f"policy{suffix}"
    proc = hindsight("video", str(tiny_run), "-o", str(out), "--episodes", "1")
    assert proc.returncode == 0, proc.stderr
    assert "51 frames" in proc.stdout  # reset frame + 50 steps
    assert out.stat().st_size > 1000

"""A resumed run says whether its replay storage came back with it."""

from __future__ import annotations

from hindsight.cli import main

LINE = ["--env", "tests.envs.synthetic:LineGoalEnv", "--algo", "dqn", "--progress", "lines"]
SMALL = ["--cycles-per-epoch", "2", "--eval-episodes", "4", "--num-envs", "2"]


def test_resuming_without_saved_storage_says_so_in_one_line_and_how_to_keep_it(tmp_path, capsys):
    out = str(tmp_path / "run")
    assert main(["train", *LINE, *SMALL, "--total-steps", "80", "--out", out]) == 0
    capsys.readouterr()
    assert main(["train", "--resume", out, "--total-steps", "160"]) == 0
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("resuming at")]
    assert len(lines) == 1, lines
    assert "with an empty replay storage" in lines[0] and "save_storage was off" in lines[0]
    assert "--save-storage" in lines[0]


def test_resuming_with_saved_storage_says_nothing_of_it(tmp_path, capsys):
    out = str(tmp_path / "run")
    args = ["--total-steps", "80", "--save-storage", "--out", out]
    assert main(["train", *LINE, *SMALL, *args]) == 0
    capsys.readouterr()
    assert main(["train", "--resume", out, "--total-steps", "160"]) == 0
    printed = capsys.readouterr().out
    assert "resuming at epoch" in printed and "empty replay storage" not in printed

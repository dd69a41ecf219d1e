"""A resumed run says whether its replay storage came back with it, and small runs keep it."""

from __future__ import annotations

from hindsight.cli import main
from hindsight.config import TrainConfig, replace
from hindsight.training.defaults import resolve_defaults
from tests.helpers import FETCH_PUSH_INFO

FETCH_PUSH = FETCH_PUSH_INFO

LINE = ["--env", "tests.envs.synthetic:LineGoalEnv", "--algo", "dqn", "--progress", "lines"]
SMALL = ["--cycles-per-epoch", "2", "--eval-episodes", "4", "--num-envs", "2"]


def test_resuming_without_saved_storage_says_so_in_one_line_and_how_to_keep_it(tmp_path, capsys):
    out = str(tmp_path / "run")
    args = ["--total-steps", "80", "--set", "save_storage=false", "--out", out]
    assert main(["train", *LINE, *SMALL, *args]) == 0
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


def saves_storage(**fields) -> tuple[bool | None, str]:
    config, note = resolve_defaults(replace(TrainConfig(), fields), FETCH_PUSH)
    return config.save_storage, note


def test_checkpoints_hold_the_storage_of_a_small_run_and_not_of_a_large_one():
    kept, note = saves_storage(total_steps=100_000)  # 100k Fetch steps: 15 MB
    assert kept and "save_storage on (the replay storage takes at most 15.2 MB)" in note
    dropped, note = saves_storage(total_steps=1_000_000)  # 1M: 152 MB, seconds per save
    assert dropped is False and "can reach 152 MB" in note and "--save-storage" in note
    assert saves_storage(total_steps=10**7, buffer_size=100_000)[0]  # the buffer caps it
    assert saves_storage(total_steps=10_000, checkpoint_every=5)[0] is False
    explicit, note = saves_storage(total_steps=10**7, save_storage=True)
    assert explicit and "save_storage" not in note  # a choice the user made is not remade

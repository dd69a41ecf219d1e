"""Kills at the worst moments lose nothing: a run killed while writing its checkpoint, while
rewriting progress.csv, at a random moment and just after a checkpoint that is then damaged
(the resume refuses it and names the good copy to take), then resumed, ends exactly like a
run that was never interrupted (the short version of `python -m benchmarks.crash`)."""

from __future__ import annotations

import pytest

from benchmarks.crash import run_harness


@pytest.mark.slow
def test_a_run_killed_four_times_ends_bit_for_bit_like_an_uninterrupted_one(tmp_path):
    result = run_harness(
        tmp_path / "crash",
        kills=4,
        total_steps=1200,  # long enough for four kills on a quiet machine
        modes=("checkpoint", "progress-rewrite", "damaged", "random"),
    )
    assert result["kills"] == 4
    assert result["kills_by_mode"]["damaged"] == 1  # refused, then resumed from the copy
    assert result["kills_by_mode"]["progress-rewrite"] == 1  # a kill mid-rewrite, on resume
    assert result["checkpoint_differences"] == []  # weights, optimisers, storage, generators
    assert result["missing_numbered_copies"] == []
    assert result["every_epoch_once"] and result["progress_rows_equal"]
    assert result["temp_files_left"] == []
    assert result["passed"]


def test_a_negative_number_of_kills_is_a_usage_error_not_a_traceback():
    import subprocess
    import sys

    cmd = [sys.executable, "-m", "benchmarks.crash", "--kills", "-1"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert "--kills: expected a whole number >= 0, got '-1'" in proc.stderr

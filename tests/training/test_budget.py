"""A budget is spent in whole cycles: when they take the run well past total_steps (over 5%),
the start-up lines say how far it will go."""

from __future__ import annotations

import pytest

from tests.test_bad_inputs import BIT, run_cli


@pytest.mark.slow  # each trains a run in-process
@pytest.mark.parametrize(
    ("flags", "said"),
    [
        (["--total-steps", "1", "--num-envs", "20"], "the run trains up to 80;"),
        (["--total-steps", "100", "--num-envs", "20"], "the run trains up to 160;"),
        (["--total-steps", "160", "--num-envs", "20"], None),
        (["--total-steps", "159", "--num-envs", "2"], None),  # cycles of 8: 160, within 5%
    ],
    ids=["one-step", "between-cycles", "whole-cycles", "close-enough"],
)
def test_a_budget_that_rounds_up_to_whole_cycles_says_so_at_start_up(capsys, tmp_path, flags, said):
    # n_bits 4: a horizon of 4, so a cycle of 20 envs is 80 env steps.
    argv = ["train", *BIT, *flags, "--set", "eval_episodes=1", "--progress", "lines"]
    assert run_cli([*argv, "--out", str(tmp_path / "run")]) == 0
    out = capsys.readouterr()
    notes = [x for x in (out.out + out.err).splitlines() if "not a whole number of cycles" in x]
    if said is None:
        assert notes == []
    else:
        assert len(notes) == 1 and said in notes[0] and "cycles of 80 env steps" in notes[0]

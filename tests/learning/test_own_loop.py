"""Learning tier: `examples/own_loop.py`, a DDPG + HER loop written against the replay component
and torch alone, learns FetchReach as a user would run it."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "own_loop.py"


@pytest.mark.learning
def test_the_own_loop_example_learns_fetch_reach(tmp_path):
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    done = subprocess.run(
        [sys.executable, str(EXAMPLE), "--steps", "5000", "--seed", "0"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    found = re.search(
        r"success rate over 20 test episodes after \d+ env steps: ([\d.]+)", done.stdout
    )
    assert found, done.stdout
    assert float(found.group(1)) >= 0.9, done.stdout

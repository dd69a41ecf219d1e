"""The commands that only read start fast: help and presets load no torch and no matplotlib,
and eval loads no trainer."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

SAVED = Path(__file__).resolve().parent / "fixtures" / "saved_runs"


@pytest.fixture
def without_torch(tmp_path) -> dict[str, str]:
    """An environment in which `import torch` and `import matplotlib` raise."""
    for name in ("torch", "matplotlib"):
        (tmp_path / f"{name}.py").write_text(f"raise ImportError('{name} is not for this')\n")
    path = os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")])
    return {**os.environ, "PYTHONPATH": path}


@pytest.mark.parametrize("args", [["--help"], ["presets"], ["train", "--help"], ["eval", "--help"]])
def test_reading_commands_start_without_torch_or_matplotlib(args, without_torch):
    proc = subprocess.run(
        [sys.executable, "-m", "hindsight", *args],
        capture_output=True,
        text=True,
        env=without_torch,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout


def test_the_shim_does_make_torch_unimportable(without_torch):
    proc = subprocess.run(
        [sys.executable, "-c", "import torch"], capture_output=True, env=without_torch
    )
    assert proc.returncode != 0


@pytest.mark.slow
def test_eval_loads_no_trainer(tmp_path):
    run = tmp_path / "run"
    shutil.copytree(SAVED / "dqn-bitflip", run)
    code = (
        "import sys; from hindsight.cli import main; "
        f"assert main(['eval', {str(run)!r}, '--episodes', '1']) == 0; "
        "loaded = [m for m in sys.modules if m.startswith('hindsight.training.')]; "
        "trainer = {'hindsight.training.train', 'hindsight.training.parts', "
        "'hindsight.training.runs', 'hindsight.training.session'}; "
        "assert not trainer & set(loaded), loaded"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr

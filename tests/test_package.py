"""The package a user installs: `python -m build` makes a wheel and an sdist, and the wheel,
installed into a fresh venv with the pinned versions, runs the command line and trains.

The fresh venv gets torch alone first (as `make` does), so the pinned build is the one taken.
"""

from __future__ import annotations

import os
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CONSTRAINTS = ROOT / "constraints.txt"

pytestmark = pytest.mark.slow


def completed(argv: list[str | Path], cwd: Path, timeout: float = 600):
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"), "PYTHONPATH": ""}
    done = subprocess.run(
        [str(a) for a in argv], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout
    )
    assert done.returncode == 0, f"{argv}\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
    return done


def run(argv: list[str | Path], cwd: Path, timeout: float = 600) -> str:
    return completed(argv, cwd, timeout).stdout


@pytest.fixture(scope="module")
def dist(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("dist")
    done = completed([sys.executable, "-m", "build", "--outdir", out, ROOT], cwd=out)
    # The SPDX license string: setuptools no longer warns of the TOML-table license.
    lines = (done.stdout + done.stderr).lower().splitlines()
    assert not [line for line in lines if "license" in line and "deprecat" in line]
    return out


def test_build_makes_a_wheel_and_an_sdist_with_the_license(dist):
    wheels, sdists = list(dist.glob("*.whl")), list(dist.glob("*.tar.gz"))
    assert len(wheels) == 1 and len(sdists) == 1, list(dist.iterdir())
    names = zipfile.ZipFile(wheels[0]).namelist()
    assert any(n.endswith("licenses/LICENSE") for n in names)
    assert any(n.endswith("config/presets/fetch-reach.toml") for n in names)
    metadata = next(n for n in names if n.endswith("METADATA"))
    text = zipfile.ZipFile(wheels[0]).read(metadata).decode()
    assert "License-Expression: MIT" in text and "Requires-Python: >=3.11\n" in text


def test_the_wheel_installs_in_a_fresh_venv_and_trains(dist, tmp_path):
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    python, hindsight = env_dir / "bin" / "python", env_dir / "bin" / "hindsight"
    pip = [python, "-m", "pip", "install", "--quiet", "--no-compile", "-c", CONSTRAINTS]
    run([*pip, "torch"], cwd=tmp_path)
    run([*pip, next(dist.glob("*.whl"))], cwd=tmp_path)
    where = run([python, "-c", "import hindsight; print(hindsight.__file__)"], cwd=tmp_path)
    assert where.startswith(str(env_dir)), where  # the installed copy, not the checkout
    assert "train" in run([hindsight, "--help"], cwd=tmp_path)
    out = tmp_path / "run"
    argv = ["train", "--preset", "fetch-reach", "--total-steps", "200", "--progress", "none"]
    run([hindsight, *argv, "--set", "eval_episodes=2", "--out", out], cwd=tmp_path)
    assert (out / "checkpoint.pt").exists() and (out / "progress.csv").exists()

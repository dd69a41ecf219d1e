"""The actor process of `collect_mode = "process"` ends with its learner, however the learner
ends (a kill -9 included), and so does multiprocessing's resource tracker."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hindsight.runio.rundir import progress_rows
from tests.test_bad_inputs import BIT


def children(pid: int) -> list[int]:
    """Processes whose parent is `pid`, read from /proc."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rpartition(")")[2].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            found.append(int(stat.parent.name))
    return found


def command(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def running(pid: int) -> bool:
    """Whether `pid` is alive (a zombie waiting to be reaped has ended)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_killed_learner_takes_its_actor_and_resource_tracker_with_it(tmp_path):
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "hindsight", "train", *BIT, "--set", "collect_mode=process",
           "--num-envs", "2", "--progress", "none", "--total-steps", "100000000",
           "--out", str(out)]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 600
        while not progress_rows(out / "progress.csv"):  # the actor has sent its episodes
            assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
            time.sleep(0.1)
        helpers = children(proc.pid)
        kinds = sorted("spawn_main" if "spawn_main" in command(p) else command(p) for p in helpers)
        assert any("resource_tracker" in k for k in kinds) and "spawn_main" in kinds, kinds
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    deadline = time.monotonic() + 120
    while any(running(pid) for pid in helpers):
        assert time.monotonic() < deadline, [p for p in helpers if running(p)]
        time.sleep(0.05)

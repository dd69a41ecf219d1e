"""The actor process of `collect_mode = "process"` ends with its learner, however the learner
ends (a kill -9 included), and so does multiprocessing's resource tracker."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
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


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_stop_between_two_cycles_stops_there_and_the_run_resumes(tmp_path):
    """A signal mid-epoch stops a collect_mode process run at the next cycle, as it stops a
    sync run: exit 143 with a checkpoint of the epoch so far, no actor process left, nothing
    leaked; `--resume` then trains the rest of the budget."""
    from benchmarks.crash import checkpoint_state

    out, marker = tmp_path / "run", tmp_path / "paused"
    cmd = [sys.executable, "-m", "hindsight", "train", *BIT, "--set", "collect_mode=process",
           "--num-envs", "2", "--set", "cycles_per_epoch=4", "--progress", "none",
           "--total-steps", "400", "--out", str(out)]  # fmt: skip
    paused = dict(os.environ, HINDSIGHT_CRASH_POINT="cycle:2", HINDSIGHT_CRASH_MARKER=str(marker))
    paused["HINDSIGHT_CRASH_SLEEP"] = "600"
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=paused)
    deadline = time.monotonic() + 600
    while not marker.exists():  # paused between the epoch's second and third cycle
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.05)
    helpers = children(proc.pid)
    lines: list[bytes] = []
    assert proc.stderr is not None
    stderr = proc.stderr
    reader = threading.Thread(target=lambda: lines.extend(iter(stderr.readline, b"")))
    reader.start()
    proc.send_signal(signal.SIGTERM)
    while not any(b"SIGTERM received" in line for line in lines):  # the stop is asked
        assert proc.poll() is None and time.monotonic() < deadline, lines
        time.sleep(0.05)
    marker.unlink()  # the run goes on to the safe point just after this hook
    proc.wait(timeout=300)
    reader.join(timeout=60)
    said = b"".join(lines).decode()
    assert proc.returncode == 143, said
    assert "checkpoint saved" in said and "stopped at once" not in said, said
    assert "leaked" not in said, said
    counters = checkpoint_state(out / "checkpoint.pt")["counters"]
    assert (counters["epoch"], counters["cycle"]) == (0, 2)
    deadline = time.monotonic() + 120
    while any(running(pid) for pid in helpers):
        assert time.monotonic() < deadline, [p for p in helpers if running(p)]
        time.sleep(0.05)
    resumed = subprocess.run(
        [sys.executable, "-m", "hindsight", "train", "--resume", str(out), "--progress", "none"],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert resumed.returncode == 0, resumed.stderr
    assert int(progress_rows(out / "progress.csv")[-1]["env_steps"]) >= 400

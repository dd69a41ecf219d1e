"""SIGINT, SIGTERM and SIGHUP stop a run cleanly: at the next safe point (between two
cycles, or after the checkpoint being written), with a checkpoint, one line that says how to
resume, and exit status 130, 143 or 129. Resumed, the run ends exactly like one that was never
interrupted. A second SIGINT exits at once, still without a traceback; so does Ctrl-C in eval.

The signals land at exact moments through the HINDSIGHT_CRASH_POINT hook
(hindsight/runio/rundir.py): the writer pauses there, the test sends the signal, waits for the
line that acknowledges it and removes the marker, and the writer goes on. No test waits a fixed
time: each waits for a file or a line, so a busy machine only makes it slower.
"""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from benchmarks.crash import checkpoint_state, compare, progress_rows
from hindsight.runio.checkpoint import load_checkpoint
from tests.test_bad_inputs import BIT

pytestmark = pytest.mark.slow  # every test trains or evaluates in a subprocess and signals it

FLAGS = [
    *BIT, "--num-envs", "2", "--seed", "3", "--set", "cycles_per_epoch=3",
    "--set", "updates_per_cycle=2", "--set", "eval_episodes=2", "--set", "save_storage=true",
    "--progress", "none", "--total-steps", "120",
]  # fmt: skip


def hindsight(*args: str) -> list[str]:
    return [sys.executable, "-m", "hindsight", *args]


@pytest.fixture(scope="module")
def whole(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("signals") / "whole"
    subprocess.run(hindsight("train", *FLAGS, "--out", str(out)), check=True, timeout=300)
    return out


def start_paused(
    out: Path, point: str, *args: str, command: str = "train"
) -> tuple[subprocess.Popen[str], Path]:
    """Start the command with FLAGS and wait until it pauses at `point` (the marker file
    exists); it goes on when the test removes the marker."""
    marker = out.parent / "marker"
    env = dict(os.environ, HINDSIGHT_CRASH_POINT=point, HINDSIGHT_CRASH_MARKER=str(marker))
    env["HINDSIGHT_CRASH_SLEEP"] = "600"
    cmd = hindsight(command, *args) if args else hindsight(command, *FLAGS, "--out", str(out))
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 600
    while not marker.exists():
        assert proc.poll() is None, proc.communicate()[1]
        assert time.monotonic() < deadline, "the command never reached the crash point"
        time.sleep(0.02)
    return proc, marker


def next_line(proc: subprocess.Popen[str]) -> str:
    """The next line the command writes to stderr (waits up to 5 minutes for it)."""
    assert proc.stderr is not None
    ready, _, _ = select.select([proc.stderr], [], [], 300)
    assert ready, "no line on stderr"
    return proc.stderr.readline()


def acknowledged(signum: int) -> str:
    name = signal.Signals(signum).name
    stop = "stopping at the next safe point; send it again to stop at once"
    return f"hindsight: {name} received: {stop}\n"


CASES = [
    # (id, signal, where it lands, exit status)
    ("sigint-between-cycles", signal.SIGINT, "cycle:4", 130),
    ("sigterm-between-cycles", signal.SIGTERM, "cycle:4", 143),
    ("sighup-between-cycles", signal.SIGHUP, "cycle:4", 129),
    ("sigint-mid-checkpoint", signal.SIGINT, "checkpoint:2", 130),
    ("sigterm-mid-checkpoint", signal.SIGTERM, "checkpoint:2", 143),
    ("sigint-after-a-checkpoint", signal.SIGINT, "saved:2", 130),
]


@pytest.mark.parametrize(
    ("signum", "point", "status"), [c[1:] for c in CASES], ids=[c[0] for c in CASES]
)
def test_a_signal_stops_cleanly_and_the_resumed_run_ends_like_an_uninterrupted_one(
    tmp_path, whole, signum, point, status
):
    out = tmp_path / "run"
    proc, marker = start_paused(out, point)
    proc.send_signal(signum)
    assert next_line(proc) == acknowledged(signum)  # at once, while the writer is paused
    marker.unlink()
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == status, err
    lines = err.splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    name = signal.Signals(signum).name
    assert lines[0].startswith(f"hindsight: interrupted ({name}) at step "), err
    assert lines[0].endswith(f"resume with: hindsight train --resume {out}"), err
    stopped = load_checkpoint(out)["counters"]
    assert f"at step {stopped['env_steps']};" in lines[0]
    if point.startswith("cycle"):
        assert stopped["cycle"] > 0  # mid-epoch: resumes at the next cycle
    resumed = subprocess.run(
        hindsight("train", "--resume", str(out)), capture_output=True, text=True, timeout=300
    )
    assert resumed.returncode == 0, resumed.stderr
    assert "warning" not in resumed.stderr
    differences = compare(
        checkpoint_state(whole / "checkpoint.pt"), checkpoint_state(out / "checkpoint.pt")
    )
    assert differences == []  # weights, optimisers, storage, generators, counters
    assert progress_rows(out / "progress.csv") == progress_rows(whole / "progress.csv")
    assert not list(out.rglob("*.tmp"))


def test_a_second_sigint_exits_at_once_without_a_traceback(tmp_path):
    out = tmp_path / "run"
    proc, _ = start_paused(out, "checkpoint:2")  # stuck in a 600 s write
    proc.send_signal(signal.SIGINT)
    assert next_line(proc) == acknowledged(signal.SIGINT)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=300)  # not after the write
    assert proc.returncode == 130, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert "SIGINT again: stopped at once" in err and f"--resume {out}" in err
    assert load_checkpoint(out)["counters"]["epoch"] == 1  # the last checkpoint stands


def test_ctrl_c_during_eval_is_one_line_and_exit_130(tmp_path, whole):
    # The marker appears when start-up is over and the episodes begin.
    proc, _ = start_paused(tmp_path / "eval", "eval", str(whole), "--episodes", "100000000",
                           command="eval")  # fmt: skip
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 130, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert "interrupted (SIGINT)" in err and out == ""


def test_the_command_handles_signals_before_importing_torch_numpy_or_gymnasium():
    code = "import sys, hindsight.__main__; print([m for m in HEAVY if m in sys.modules])"
    heavy = "HEAVY = ('torch', 'numpy', 'gymnasium', 'matplotlib'); "
    proc = subprocess.run([sys.executable, "-c", heavy + code], capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stdout.strip() == "[]", proc.stdout + proc.stderr


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_at_the_first_moment_of_start_up_is_one_line(tmp_path, signum):
    # The marker appears once the handler is in place, before any heavy import.
    proc, _ = start_paused(tmp_path / "run", "startup")
    proc.send_signal(signum)
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 128 + signum, err
    name = signal.Signals(signum).name
    assert err == f"hindsight: interrupted ({name}); nothing was left half-written\n"
    assert out == "" and not (tmp_path / "run").exists()


def test_a_stop_in_a_cycle_too_long_to_finish_exits_within_the_grace(tmp_path):
    # A cycle of a million episode batches: its end would never come.
    out = tmp_path / "run"
    flags = [*FLAGS, "--set", "episodes_per_cycle=1000000", "--out", str(out)]
    marker = tmp_path / "marker"
    env = dict(os.environ, HINDSIGHT_CRASH_POINT="collect:3", HINDSIGHT_CRASH_MARKER=str(marker))
    env.update(HINDSIGHT_CRASH_SLEEP="600", HINDSIGHT_STOP_GRACE_S="1")
    proc = subprocess.Popen(
        hindsight("train", *flags), env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True,
    )  # fmt: skip
    deadline = time.monotonic() + 600
    while not marker.exists():  # inside the first cycle, signals deferred
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()[1]
        time.sleep(0.02)
    proc.send_signal(signal.SIGTERM)
    assert next_line(proc) == acknowledged(signal.SIGTERM)
    marker.unlink()
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 143, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert "the cycle under way is too long to finish; stopped at once" in err


def test_sigterm_during_video_is_one_line_without_renderer_noise(tmp_path):
    pytest.importorskip("gymnasium_robotics")
    run = Path(__file__).parents[1] / "fixtures" / "saved_runs" / "ddpg-fetchreach"
    video = ["-o", str(tmp_path / "policy.mp4"), "--episodes", "1000"]
    proc, _ = start_paused(tmp_path / "video", "video", str(run), *video, command="video")
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 143, err
    # The saved run is of the earlier config shape: its migration says so in one note.
    lines = [line for line in err.splitlines() if "config of the earlier shape" not in line]
    assert lines == ["hindsight: interrupted (SIGTERM); nothing was left half-written"], err
    assert out == "" and not (tmp_path / "policy.mp4").exists()

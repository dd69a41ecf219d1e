"""One writer per run directory, and no run replaced by accident.

A training process holds an exclusive `flock` on the run directory itself (no lock file is
left behind) for as long as it writes there; the kernel drops the lock when the process ends,
however it ends. A second `train --out` or `--resume` of the same directory is refused with
the holder's PID (read from /proc/locks). Readers (`eval`, `plot`, `video`) take no lock.

`train --out DIR` refuses a DIR that already holds a run: `--resume DIR` continues it and
`--overwrite` replaces it, removing every file a run writes (never mixing two runs' numbered
copies) and leaving other files alone.
"""

from __future__ import annotations

import fcntl
import json
import os
import shutil
from pathlib import Path

from hindsight.config.checks import ConfigError

RUN_FILES = (
    "config.json",
    "env.json",
    "progress.csv",
    "checkpoint.pt",
    "learning_curve.png",
    "error.log",
)
RUN_FOLDERS = ("checkpoints", "tensorboard", "ranks")
"""ranks: the checkpoints of ranks other than 0 (`runio.ranks`)."""
_held: dict[Path, int] = {}
"""Run directories this process holds the lock of -> the locked descriptor."""


class RunLockedError(ConfigError):
    """Another process is writing the run directory."""


def holds_run(out: str | Path) -> bool:
    """Whether `out` holds (part of) a run: its config, progress, a checkpoint or copies."""
    path = Path(out)
    return any((path / name).exists() for name in RUN_FILES[:4]) or any(
        (path / "checkpoints").glob("*.pt")
    )


def check_new_run(out: str | Path, overwrite: bool) -> None:
    """`train --out OUT` without --resume: OUT must hold no run unless --overwrite is given,
    and no other process may be writing it."""
    path = Path(out)
    if not path.is_dir() or not holds_run(path):
        return
    check_unlocked(path)
    if overwrite:
        return
    raise ConfigError(
        f"--out {out} already holds a run ({describe_run(path)}); continue it with "
        f"`hindsight train --resume {out}`, or pass --overwrite to delete it and start over"
    )


def describe_run(path: Path) -> str:
    """'ddpg on FetchReach-v4, 12 rows in progress.csv', from what is readable."""
    try:
        config = json.loads((path / "config.json").read_text())
        what = f"{config['algo']} on {config['env_id']}"
    except (OSError, ValueError, KeyError, TypeError):
        what = "a run"
    try:
        rows = max(len((path / "progress.csv").read_text().splitlines()) - 1, 0)
    except OSError:
        return what
    return f"{what}, {rows} rows in progress.csv"


def clear_run(out: str | Path) -> list[Path]:
    """Delete every file and folder a run writes in `out` (--overwrite); others stay."""
    path, removed = Path(out), []
    for name in RUN_FILES:
        if (path / name).exists():
            (path / name).unlink()
            removed.append(path / name)
    for name in RUN_FOLDERS:
        if (path / name).is_dir():
            shutil.rmtree(path / name)
            removed.append(path / name)
    return removed


def acquire(out: str | Path) -> None:
    """Take the writer's lock on the directory `out` (which must exist) for this process's
    lifetime, or refuse with the holder's PID. Taking a lock already held here is a no-op."""
    path = Path(out).resolve()
    if path in _held:
        return
    fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        raise _locked(out, path) from None
    _held[path] = fd


def release(out: str | Path) -> None:
    fd = _held.pop(Path(out).resolve(), None)
    if fd is not None:
        os.close(fd)


def check_unlocked(out: str | Path) -> None:
    """Refuse if another process holds the lock of `out`; takes no lock itself."""
    path = Path(out).resolve()
    if path in _held or not path.is_dir():
        return
    acquire(path)
    release(path)


def holder_pid(path: Path) -> int | None:
    """The PID holding a flock on `path`, from /proc/locks (Linux), else None."""
    try:
        st = os.stat(path)
        lines = Path("/proc/locks").read_text().splitlines()
    except OSError:
        return None
    device = f"{os.major(st.st_dev):02x}:{os.minor(st.st_dev):02x}:{st.st_ino}"
    for line in lines:
        fields = line.split()
        if "FLOCK" in fields and device in fields and fields[fields.index(device) - 1].isdigit():
            pid = int(fields[fields.index(device) - 1])
            if pid != os.getpid():
                return pid
    return None


def _locked(out: str | Path, path: Path) -> RunLockedError:
    pid = holder_pid(path)
    who = f"process {pid}" if pid else "another process"
    return RunLockedError(
        f"{out} is being written by {who} (it holds the run's lock); wait for it to finish or "
        f"stop it{f' (kill -INT {pid})' if pid else ''}, or train into another --out"
    )

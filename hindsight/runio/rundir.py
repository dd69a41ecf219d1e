"""A run directory's safety rules: writable before any env is built, no orphaned temp files,
files replaced atomically, and a checkpoint resumed only into the run it came from.

`crash_point` (runio.crashpoint) is the test hook at which a kill harness lands its kills.
"""

from __future__ import annotations

import contextlib
import csv
import errno
import json
import os
import resource
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from hindsight.config.build import flatten
from hindsight.config.checks import ConfigError
from hindsight.config.migrate import current_shape
from hindsight.runio.crashpoint import crash_point

TEMP_SUFFIX = ".tmp"
IDENTITY_KEYS = ("algo", "env_id", "horizon")
"""Fields a resumed run may not change: its checkpoint only fits the run it came from."""
RESUME_MAY_CHANGE = (
    "total_steps",
    "time_limit_s",
    "progress",
    "tensorboard",
    "torch_threads",
    "device",
    "checkpoint_every",
    "save_storage",
    "out",
)
"""The only fields a resume may change: the budget and where output goes. Anything else
(a seed, a batch size) would leave config.json describing a run that never happened."""
_umask = os.umask(0o022)
os.umask(_umask)
_FILE_MODE = 0o666 & ~_umask


def check_out_dir(out: str | Path) -> None:
    """`out` must be a directory (or not exist yet) under a writable directory. Nothing is
    created: a probe file is written in the nearest existing folder and removed again."""
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise ConfigError(f"--out {out} is an existing file, not a directory; give a directory")
    probe = path
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise ConfigError(
            f"--out {out} lies under the file {probe}, which cannot hold a directory; "
            "give a path under a directory"
        )
    try:
        fd, name = tempfile.mkstemp(prefix=".hindsight-probe-", dir=probe)
    except OSError as exc:
        raise ConfigError(
            f"--out {out} is not writable ({exc.strerror} in {probe}); give a directory you "
            "can write to"
        ) from None
    os.close(fd)
    os.unlink(name)


def remove_orphans(out: str | Path) -> list[Path]:
    """Delete temp files that a killed writer left in `out` and `out/checkpoints`, and in
    those two folders of each rank's own `out/ranks/rank_K` (`runio.ranks`)."""
    removed = []
    homes = [Path(out), *sorted(Path(out).glob("ranks/rank_*"))]
    for folder in [f for home in homes for f in (home, home / "checkpoints")]:
        if folder.is_dir():
            for tmp in folder.glob(f"*{TEMP_SUFFIX}"):
                tmp.unlink(missing_ok=True)
                removed.append(tmp)
    return removed


def atomic_write_text(path: str | Path, text: str, crash_name: str | None = None) -> Path:
    """Write a temp file beside `path`, fsync it, then rename it over `path`."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=TEMP_SUFFIX, dir=path.parent)
    try:
        os.chmod(tmp, _FILE_MODE)  # mkstemp's 0600 would hide logs from other users
        try:
            with os.fdopen(fd, "w", newline="") as f:
                f.write(text)
                f.flush()
                os.fsync(f.fileno())
        except OSError as exc:
            raise disk_full_error(path, len(text.encode()), exc) from exc
        if crash_name:
            crash_point(crash_name)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


class DiskFullError(OSError):
    """A write failed for want of space; the message names the path and the space needed."""


def disk_full_error(path: Path, needed: int | None, exc: BaseException) -> BaseException:
    """`exc` as a DiskFullError naming `path` and about `needed` bytes when the disk under
    `path` is full (or has less free than `needed`), else `exc` itself."""
    try:
        free = shutil.disk_usage(path.parent).free
    except OSError:
        free = None
    short = needed is not None and free is not None and free < needed
    code = getattr(exc, "errno", None)
    if code in (errno.EFBIG, errno.EDQUOT) or (code is None and not short and _torn(exc)):
        return _cannot_write(path, needed, code)
    if code != errno.ENOSPC and not short:
        return exc
    size = f"about {_size(needed)}" if needed is not None else "more space"
    left = f"{_size(free)} free" if free is not None else "no space"
    return DiskFullError(
        errno.ENOSPC,
        f"no space left to write {path}: it needs {size} and the disk has {left}; free "
        "some space (or write elsewhere) and run it again",
    )


def _torn(exc: BaseException) -> bool:
    """Whether `exc` is torch's writer stopping part-way (it names no errno)."""
    text = str(exc)
    return isinstance(exc, RuntimeError) and ("inline_container" in text or "Writer" in text)


def _cannot_write(path: Path, needed: int | None, code: int | None) -> DiskFullError:
    limit = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
    ulimit = "" if limit == resource.RLIM_INFINITY else f" (ulimit -f: {_size(limit)})"
    why = {
        errno.EDQUOT: "the disk quota is used up",
        errno.EFBIG: f"the file would pass a file-size limit{ulimit} or the filesystem's "
        "largest file (4 GB on FAT32)",
    }.get(
        code or 0, f"the write stopped part-way: a file-size limit{ulimit}, a quota or a full disk"
    )
    size = f" (about {_size(needed)})" if needed is not None else ""
    return DiskFullError(
        code or errno.EIO,
        f"cannot write {path}{size}: {why}; raise the limit or write elsewhere, and run it again",
    )


def _size(n: int) -> str:
    value = float(n)
    for unit in ("B", "KB", "MB", "GB"):
        if value < 1000:
            return f"{value:.0f} {unit}" if unit == "B" else f"{value:.1f} {unit}"
        value /= 1000
    return f"{value:.1f} TB"


@contextlib.contextmanager
def atomic_output(path: str | Path) -> Iterator[Path]:
    """A temp path beside `path` with the same suffix (writers pick the format from it);
    renamed over `path` once the block succeeds, deleted otherwise, so a full disk never
    leaves a 0-byte or half-written file in `path`'s place."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(
        prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}", dir=path.parent
    )
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.chmod(tmp, _FILE_MODE)
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise disk_full_error(path, None, exc) from exc
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def check_resume(run_dir: str | Path, saved: dict[str, Any], overrides: dict[str, Any]) -> None:
    """The checkpoint's config `saved` must be the run in `run_dir`, and `overrides` may not
    turn it into another run (algo, env, horizon or network sizes)."""
    run = f"{saved.get('algo')} on {saved.get('env_id')}"
    for key, value in overrides.items():
        part = key.split(".")
        if part[-1].endswith("lr"):
            raise ConfigError(
                f"cannot change {key} when resuming {run_dir}: learning rates are restored with "
                "the optimiser state; start a new run with a fresh --out to use another"
            )
        if key in IDENTITY_KEYS or part[-1] == "hidden_sizes":
            old = _get(saved, part)
            if _same(old, value):
                continue
            raise ConfigError(
                f"cannot resume {run_dir} ({run}) with {key}={value!r}: its checkpoint holds "
                f"{key}={old!r}; drop that flag, or start a new run with a fresh --out"
            )
        if part[0] not in RESUME_MAY_CHANGE and not _same(_get(saved, part), value):
            raise ConfigError(
                f"cannot change {key} when resuming {run_dir}: its checkpoint holds "
                f"{key}={_get(saved, part)!r} and a resumed run keeps its config (only "
                f"{', '.join(RESUME_MAY_CHANGE[:-1])} may change); drop that flag, or start a "
                "new run with a fresh --out"
            )
    _check_config_json(run_dir, saved, run)


def _get(config: dict[str, Any], part: list[str]) -> Any:
    node: Any = config
    for key in part:
        node = node.get(key) if isinstance(node, dict) else None
    return node


def _check_config_json(run_dir: str | Path, saved: dict[str, Any], run: str) -> None:
    """config.json beside the checkpoint must be this run's and say what it holds."""
    config_json = Path(run_dir) / "config.json"
    if config_json.exists():
        try:
            on_disk = json.loads(config_json.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError):
            on_disk = None
        if isinstance(on_disk, dict):
            on_disk = current_shape(on_disk)  # a run of an earlier version too
        else:
            raise ConfigError(
                f"{config_json} is not a JSON config; restore it, or delete it to resume from "
                "the checkpoint's own config"
            )
        for key in IDENTITY_KEYS:
            if key in on_disk and not _same(on_disk[key], saved.get(key)):
                raise ConfigError(
                    f"checkpoint.pt in {run_dir} is a {run} run but its config.json says "
                    f"{key}={on_disk[key]!r}: the checkpoint was copied from another run; "
                    "put back this run's checkpoint or resume the run it came from"
                )
        for key, value in flatten(on_disk).items():
            old = _get(saved, key.split("."))
            if key.split(".")[0] in RESUME_MAY_CHANGE or not _has(saved, key) or _same(old, value):
                continue
            raise ConfigError(
                f"{config_json} says {key}={value!r} but checkpoint.pt was trained with "
                f"{key}={old!r}: config.json is a record, not read on resume; undo the edit "
                "(or delete config.json: resume rewrites it), and pass --total-steps and other "
                "allowed changes as flags"
            )


def _has(config: dict[str, Any], key: str) -> bool:
    node: Any = config
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            return False
        node = node[part]
    return True


def check_progress(run_dir: str | Path, epoch: int, env_steps: int) -> None:
    """progress.csv's row for the checkpoint's epoch must have the checkpoint's env steps."""
    path = Path(run_dir) / "progress.csv"
    if not path.exists():
        return
    for row in _rows(path):
        if row.get("epoch") == str(epoch) and row.get("env_steps") not in (str(env_steps), None):
            raise ConfigError(
                f"{path} logs epoch {epoch} at {row['env_steps']} env steps but checkpoint.pt "
                f"was saved at {env_steps}: they come from different runs; put back this "
                "run's files or start a new run with a fresh --out"
            )


def check_spaces(run_dir: str | Path, saved: dict[str, Any], built: Any) -> None:
    """The env built for a resumed run must have the spaces the checkpoint was trained on."""
    for key in ("obs_dim", "goal_dim", "action_dim", "horizon", "discrete_actions"):
        if key in saved and saved[key] != getattr(built, key):
            raise ConfigError(
                f"the env built to resume {run_dir} has {key}={getattr(built, key)} but its "
                f"checkpoint was trained with {key}={saved[key]}; resume with the env and "
                "env_kwargs it was trained on"
            )


def progress_rows(path: str | Path) -> list[dict[str, str]]:
    """The rows of a progress.csv, or none if it is missing or unreadable."""
    return _rows(Path(path))


def _rows(path: Path) -> list[dict[str, str]]:
    """The rows of a progress.csv, less a last line torn by a power cut (it has no end)."""
    try:
        text = read_raw(path)
        rows = list(csv.DictReader(text.splitlines(keepends=True)))
    except (OSError, UnicodeDecodeError, csv.Error):
        return []
    return rows if text.endswith(("\n", "\r")) else rows[:-1]


def read_raw(path: Path) -> str:
    """A text file's content with its line ends as written (no newline translation)."""
    with open(path, newline="") as f:
        return f.read()


def _same(a: Any, b: Any) -> bool:
    return json.dumps(a) == json.dumps(b)

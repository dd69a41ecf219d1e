"""Checks that keep a resume from losing work: a checkpoint's digest (a damaged file is
refused, not trained on) and the run's later files (a checkpoint older than them, restored
from a backup say, is refused rather than rewinding the run over them)."""

from __future__ import annotations

import hashlib
import re
from pathlib import Path
from typing import Any

import torch

from hindsight.config.checks import ConfigError
from hindsight.runio.rundir import progress_rows, read_raw

DIGEST_KEY = "digest"
"""The entry of a checkpoint file that holds the digest of all its other entries."""
_COPY = re.compile(r"epoch_(\d+)\.pt")


def digest(data: dict[str, Any]) -> str:
    """BLAKE2b of every entry but the digest itself: keys, tensors' dtypes, shapes and bytes,
    and the plain values, in their order (a loaded file keeps the order it was saved in)."""
    h = hashlib.blake2b(digest_size=16)
    _feed(h, {k: v for k, v in data.items() if k != DIGEST_KEY})
    return h.hexdigest()


def _feed(h: Any, value: Any) -> None:
    if torch.is_tensor(value):
        t = value.detach().cpu().contiguous().reshape(-1)
        h.update(f"T{t.dtype}{tuple(value.shape)}".encode())
        h.update(t.view(torch.uint8).numpy().data if t.numel() else b"")
    elif isinstance(value, dict):
        h.update(f"D{len(value)}".encode())
        for key, item in value.items():
            h.update(repr(key).encode())
            _feed(h, item)
    elif isinstance(value, (list, tuple)):
        h.update(f"L{len(value)}".encode())
        for item in value:
            _feed(h, item)
    else:
        h.update(f"V{value!r};".encode())


def intact(data: dict[str, Any]) -> bool:
    """Whether a loaded checkpoint matches its digest (files saved without one pass)."""
    saved = data.get(DIGEST_KEY)
    return saved is None or saved == digest(data)


def numbered_copies(run_dir: Path) -> dict[int, Path]:
    """RUN/checkpoints/epoch_N.pt by epoch N."""
    found = {}
    for path in (run_dir / "checkpoints").glob("epoch_*.pt"):
        match = _COPY.fullmatch(path.name)
        if match:
            found[int(match.group(1))] = path
    return dict(sorted(found.items()))


def check_no_later_work(run_dir: str | Path, epoch: int) -> None:
    """Refuse to resume RUN/checkpoint.pt (at `epoch` epochs done) when progress.csv or a
    numbered copy holds later epochs: the resumed run would write over them. One epoch ahead
    is what a kill between the row, the copy and the checkpoint leaves, and is resumed."""
    run_dir = Path(run_dir)
    if (run_dir / "progress.csv").exists():
        progress_text(run_dir / "progress.csv")  # damaged: refused before anything is written
    rows = [int(r["epoch"]) for r in progress_rows(run_dir / "progress.csv") if _whole(r)]
    copies = numbered_copies(run_dir)
    later_rows = [e for e in rows if e > epoch + 1]
    later_copies = [e for e in copies if e > epoch + 1]
    if not later_rows and not later_copies:
        return
    found = []
    if later_rows:
        found.append(f"progress.csv logs epoch {max(later_rows)}")
    if later_copies:
        found.append(f"{copies[max(later_copies)].relative_to(run_dir)} exists")
    latest = f"cp {copies[max(copies)]} {run_dir / 'checkpoint.pt'}" if copies else None
    choice = f"to continue from the latest: {latest}; " if latest else ""
    raise ConfigError(
        f"{run_dir / 'checkpoint.pt'} is at epoch {epoch} but {' and '.join(found)}: resuming "
        f"would write over that later work, so it is refused; {choice}to go on from epoch "
        f"{epoch}, first move aside the progress.csv rows and numbered copies after it"
    )


def _whole(row: dict[str, str]) -> bool:
    return (row.get("epoch") or "").isdigit()


def progress_text(path: Path) -> str:
    """progress.csv's text, or a one-line refusal naming it if it is not text."""
    try:
        return read_raw(path)
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"{path} is damaged: byte {exc.start + 1} is not text, so its rows cannot be "
            "kept; restore it from a copy you trust, or move it aside to resume without them"
        ) from None

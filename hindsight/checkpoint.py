"""Atomic checkpoints that load with `weights_only=True` and fail with a clear reason."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import torch

from hindsight.guards import check_finite_state
from hindsight.rundir import TEMP_SUFFIX, crash_point

FORMAT = "hindsight-checkpoint"
VERSION = 1
CHECKPOINT_NAME = "checkpoint.pt"


class CheckpointError(RuntimeError):
    """A checkpoint is missing, corrupt or incompatible; the message names the file."""


def save_checkpoint(path: str | Path, payload: dict[str, Any]) -> Path:
    """Write to a temp file in the same folder, fsync, then rename over `path`: a crash
    mid-save leaves the previous checkpoint intact. Non-finite weights are never saved."""
    path = Path(path)
    check_finite_state({k: v for k, v in payload.items() if k != "storage"}, f"saving {path}")
    path.parent.mkdir(parents=True, exist_ok=True)
    data = {"format": FORMAT, "version": VERSION, **_to_tensors(payload)}
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=TEMP_SUFFIX, dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            torch.save(data, f)
            f.flush()
            os.fsync(f.fileno())
        crash_point("checkpoint")
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def save_checkpoints(latest: Path, payload: dict[str, Any], numbered: Path | None) -> Path:
    """The latest checkpoint and, if `numbered`, a numbered copy. The copy is written first
    and hard-linked into place as the latest, so a kill at any moment leaves the latest
    checkpoint valid and never loses a numbered copy of an epoch the latest has reached."""
    if numbered is None:
        return save_checkpoint(latest, payload)
    save_checkpoint(numbered, payload)
    crash_point("numbered")
    fd, tmp = tempfile.mkstemp(prefix=latest.name + ".", suffix=TEMP_SUFFIX, dir=latest.parent)
    os.close(fd)
    os.unlink(tmp)
    try:
        os.link(numbered, tmp)
    except OSError:  # a filesystem without hard links: write the file a second time
        return save_checkpoint(latest, payload)
    os.replace(tmp, latest)
    return latest


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    path = Path(path)
    if path.is_dir():
        path = path / CHECKPOINT_NAME
    if not path.exists():
        raise CheckpointError(
            f"no checkpoint at {path}: train first (hindsight train --out DIR) or point to a "
            "run directory that holds checkpoint.pt"
        )
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:
        raise CheckpointError(
            f"checkpoint {path} is corrupt or not a hindsight checkpoint ({type(exc).__name__}: "
            f"{str(exc).splitlines()[0] if str(exc) else ''}); retrain or restore it from a copy"
        ) from exc
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise CheckpointError(f"{path} is not a hindsight checkpoint (no '{FORMAT}' marker)")
    if data.get("version") != VERSION:
        raise CheckpointError(
            f"{path} has checkpoint version {data.get('version')}; this hindsight reads "
            f"version {VERSION}"
        )
    return data


def _to_tensors(value: Any) -> Any:
    """numpy arrays -> tensors, so the file needs no pickled numpy objects."""
    if isinstance(value, np.ndarray):
        return torch.from_numpy(np.ascontiguousarray(value))
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, dict):
        return {k: _to_tensors(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return type(value)(_to_tensors(v) for v in value)
    return value

"""Where a run's figures go: progress.csv (always), the console, TensorBoard (optional).

On a terminal the console shows a live bar (env steps, steps/s, last success, ETA); when
stdout is not a terminal (CI, log files) it prints one plain line per epoch instead, so logs
hold no carriage returns or escape codes.
"""

from __future__ import annotations

import csv
import io
import os
import sys
import time
from pathlib import Path
from typing import Any, TextIO

from hindsight.runio.integrity import progress_text
from hindsight.runio.rundir import atomic_write_text, crash_point, disk_full_error


class ProgressLogger:
    heartbeat_s = 30.0
    """In lines mode, a line at least this often while an epoch runs (slow envs)."""

    def __init__(
        self,
        path: Path,
        total_steps: int,
        enabled: bool = True,
        progress: str = "auto",
        tensorboard_dir: Path | None = None,
        resume_epoch: int = 0,
        stream: TextIO | None = None,
        saved_row: dict[str, Any] | None = None,
        resuming: bool = False,
    ) -> None:
        self.path = path
        self.enabled = enabled
        self.stream = stream or sys.stdout
        self._fields: list[str] | None = None
        self.last_row: dict[str, Any] | None = saved_row
        """The latest row written, as `{"fields": [...], "line": "..."}`: checkpoints keep it
        so that a resume can put back a row that a power cut tore or a kill lost."""
        if enabled and (resume_epoch > 0 or resuming):
            self._fields, notes = repair_progress(path, resume_epoch, saved_row)
            for note in notes:
                print(f"hindsight: warning: {note}", file=sys.stderr, flush=True)
        mode = progress if progress != "auto" else ("bar" if self.stream.isatty() else "lines")
        self.mode = mode if enabled else "none"
        self._bar: Any = None
        if self.mode == "bar":
            from tqdm import tqdm

            self._bar = tqdm(
                total=total_steps, unit="step", dynamic_ncols=True, file=self.stream, smoothing=0.1
            )
        self._last_line = time.monotonic()
        self._epoch_start: tuple[float, int] | None = None
        self._tb: Any = None
        if enabled and tensorboard_dir is not None:
            self._tb = _summary_writer(tensorboard_dir)

    def steps(self, env_steps: int) -> None:
        """Move the live bar to `env_steps`; in lines mode print a heartbeat line when none
        was printed for `heartbeat_s` (an epoch of a slow env can take minutes)."""
        if self._bar is not None:
            self._bar.update(env_steps - self._bar.n)
            return
        now = time.monotonic()
        if self._epoch_start is None:
            self._epoch_start = (now, env_steps)
        if self.mode == "lines" and now - self._last_line >= self.heartbeat_s:
            t0, s0 = self._epoch_start
            rate = (env_steps - s0) / max(now - t0, 1e-9)
            print(
                f"  ... steps {env_steps:9d}  ({rate:.1f} steps/s; epoch still running)",
                file=self.stream,
                flush=True,
            )
            self._last_line = now

    def log(self, row: dict[str, float]) -> None:
        if not self.enabled:
            return
        self.last_row = self._write_csv(row)
        if self._tb is not None:
            for key, value in row.items():
                if key not in ("env_steps", "epoch"):
                    self._tb.add_scalar(_tb_tag(key), value, int(row["env_steps"]))
            self._tb.flush()
        if self._bar is not None:
            self.steps(int(row["env_steps"]))
            self._bar.set_postfix(
                epoch=int(row["epoch"]), success=f"{row['eval_success_rate']:.2f}", refresh=True
            )
        elif self.mode == "lines":
            self._last_line, self._epoch_start = time.monotonic(), None
            print(
                f"epoch {int(row['epoch']):4d}  steps {int(row['env_steps']):9d}  "
                f"success {row['eval_success_rate']:.3f}  return {row['eval_return']:8.2f}  "
                f"wall {row['wall_seconds']:8.1f}s",
                file=self.stream,
                flush=True,
            )

    def message(self, text: str) -> None:
        if self.mode == "none":
            return
        if self._bar is not None:
            self._bar.write(text, file=self.stream)
        else:
            print(text, file=self.stream, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
        if self._tb is not None:
            self._tb.close()

    def _write_csv(self, row: dict[str, float]) -> dict[str, Any]:
        new_file = self._fields is None
        if self._fields is None:
            self._fields = list(row)
        text = io.StringIO()
        writer = csv.DictWriter(text, fieldnames=self._fields, extrasaction="ignore")
        if new_file:
            writer.writeheader()
        writer.writerow(row)
        line = text.getvalue()
        try:
            with open(self.path, "w" if new_file else "a", newline="") as f:
                # A kill mid-row leaves a short last line; resume puts it back from the
                # checkpoint or drops it (`repair_progress`).
                f.write(line[: len(line) // 2])
                f.flush()
                crash_point("progress-append")
                f.write(line[len(line) // 2 :])
                f.flush()
                os.fsync(f.fileno())
        except OSError as exc:
            raise disk_full_error(self.path, len(line), exc) from exc
        return {"fields": list(self._fields), "line": line.splitlines(keepends=True)[-1]}


def _truncate_after(path: Path, epoch: int) -> list[str] | None:
    """`repair_progress` without a saved row; returns the fields kept."""
    return repair_progress(path, epoch)[0]


def repair_progress(
    path: Path, epoch: int, saved: dict[str, Any] | None = None
) -> tuple[list[str] | None, list[str]]:
    """Keep the rows of epochs 1..`epoch` (the checkpoint being resumed), each once; rows
    logged after it (a kill between log and save) are dropped. A row cut short (a kill
    mid-append, or a power cut that kept part of the last line, e.g. 0.001 as 0.0: a torn
    line has no line end) is dropped too, and the checkpoint's own row (`saved`, from
    `ProgressLogger.last_row`) is put back. Returns the fields and one note per repair or
    loss. The file is replaced atomically, so a kill here loses nothing."""
    fields, by_epoch, notes = _read_rows(path, epoch)
    if saved and (not fields or saved["fields"] == fields):
        fields = list(saved["fields"])
        row = next(csv.DictReader(io.StringIO(saved["line"]), fieldnames=fields))
        if by_epoch.get(epoch) != row:
            what = "differed from checkpoint.pt's record" if epoch in by_epoch else "was missing"
            if epoch in notes:
                what = notes.pop(epoch)
            notes[epoch] = f"the row of epoch {epoch} {what}; put back from checkpoint.pt"
            by_epoch[epoch] = row
    if not fields or "epoch" not in fields:
        return None, list(notes.values())
    missing = [e for e in range(1, epoch + 1) if e not in by_epoch]
    if missing:
        notes[0] = (
            f"{path} lacks the rows of epoch(s) {_spans(missing)} (cut short or deleted); "
            "they cannot be restored, training continues"
        )
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=fields)
    writer.writeheader()
    writer.writerows(by_epoch[e] for e in sorted(by_epoch))
    atomic_write_text(path, text.getvalue(), crash_name="progress-rewrite")
    return fields, [notes[k] for k in sorted(notes)]


def _read_rows(
    path: Path, epoch: int
) -> tuple[list[str], dict[int, dict[str, str]], dict[int, str]]:
    """The header, the complete rows of epochs 1..`epoch` (first of each), and notes about
    rows of those epochs that were cut short (by epoch)."""
    if not path.exists():
        return [], {}, {}
    text = progress_text(path)
    notes: dict[int, str] = {}
    reader = csv.DictReader(io.StringIO(text))
    fields = list(reader.fieldnames or [])
    by_epoch: dict[int, dict[str, str]] = {}
    rows = list(reader)
    torn = bool(rows) and not text.endswith(("\n", "\r"))
    for i, r in enumerate(rows):
        kept = _epoch_of(r, fields)
        if torn and i == len(rows) - 1:
            if kept is not None and kept <= epoch and kept not in by_epoch:
                notes[kept] = "was cut short (its line has no end)"
            continue
        if kept is not None and kept <= epoch:
            by_epoch.setdefault(kept, r)
    return fields, by_epoch, notes


def _spans(epochs: list[int]) -> str:
    """[3, 4, 5, 9] -> '3-5, 9'."""
    spans: list[list[int]] = []
    for e in epochs:
        if spans and e == spans[-1][1] + 1:
            spans[-1][1] = e
        else:
            spans.append([e, e])
    return ", ".join(str(a) if a == b else f"{a}-{b}" for a, b in spans)


def _epoch_of(row: dict[str, str | None], fields: list[str]) -> int | None:
    """The epoch of a complete row, or None for a row a kill cut short."""
    if None in row or any(row.get(k) in (None, "") for k in fields[-1:]):
        return None
    try:
        return int(float(row["epoch"] or ""))
    except (KeyError, ValueError):
        return None


def _tb_tag(key: str) -> str:
    if key.startswith("time_"):
        return f"time/{key[5:]}"
    if key.startswith(("eval_", "train_")):
        return key.replace("_", "/", 1)
    return f"train/{key}"


def _summary_writer(log_dir: Path) -> Any:
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError as exc:
        raise RuntimeError(
            "--tensorboard needs the tensorboard package: pip install 'hindsight-rl[tensorboard]'"
        ) from exc
    return SummaryWriter(log_dir=str(log_dir))

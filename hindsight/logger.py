"""progress.csv (one row per evaluation) and one console line per epoch."""

from __future__ import annotations

import csv
import sys
from pathlib import Path
from typing import TextIO


class ProgressLogger:
    def __init__(self, path: Path, enabled: bool = True, stream: TextIO | None = None) -> None:
        self.path = path
        self.enabled = enabled
        self.stream = stream or sys.stdout
        self._fields: list[str] | None = None

    def log(self, row: dict[str, float]) -> None:
        if not self.enabled:
            return
        new_file = self._fields is None
        if self._fields is None:
            self._fields = list(row)
        with open(self.path, "w" if new_file else "a", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=self._fields, extrasaction="ignore")
            if new_file:
                writer.writeheader()
            writer.writerow(row)
        print(
            f"epoch {int(row['epoch']):4d}  steps {int(row['env_steps']):9d}  "
            f"success {row['eval_success_rate']:.3f}  return {row['eval_return']:8.2f}  "
            f"wall {row['wall_seconds']:8.1f}s",
            file=self.stream,
            flush=True,
        )

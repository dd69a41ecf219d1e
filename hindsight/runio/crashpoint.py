"""A test hook: with HINDSIGHT_CRASH_POINT=NAME[:N] in the environment, the N-th time
(default 1) a process reaches `crash_point(NAME)` it creates the file named by
HINDSIGHT_CRASH_MARKER and pauses (HINDSIGHT_CRASH_SLEEP seconds, default 60, or until the
marker is removed), so a kill harness can land a kill or a signal exactly there. Standard
library only: the command reaches its first point before its heavy imports."""

from __future__ import annotations

import os
import time
from collections import Counter
from pathlib import Path

_hits: Counter[str] = Counter()


def crash_point(name: str) -> None:
    """Pause here for a kill when HINDSIGHT_CRASH_POINT names this point (tests only)."""
    wanted = os.environ.get("HINDSIGHT_CRASH_POINT")
    if not wanted or wanted.partition(":")[0] != name:
        return
    _hits[name] += 1
    if _hits[name] != int(wanted.partition(":")[2] or 1):
        return
    marker = os.environ.get("HINDSIGHT_CRASH_MARKER")
    until = time.monotonic() + float(os.environ.get("HINDSIGHT_CRASH_SLEEP", "60"))
    if not marker:
        time.sleep(max(0.0, until - time.monotonic()))
        return
    Path(marker).write_text(name)
    while Path(marker).exists() and time.monotonic() < until:  # removing it lets the run go on
        time.sleep(0.01)

"""Shared bits of the benchmarks: timing and result files."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

RESULTS = Path(__file__).resolve().parent / "results"


def time_per_call(fn: Callable[[], Any], calls: int, repeats: int = 5) -> float:
    """Best-of-`repeats` mean seconds per call over `calls` calls (best filters other load)."""
    fn()
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(calls):
            fn()
        best = min(best, (time.perf_counter() - start) / calls)
    return best


def write_result(name: str, figures: dict[str, Any]) -> None:
    """benchmarks/results/<name>.json, then the figures as the last printed line."""
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / f"{name}.json").write_text(json.dumps(figures, indent=2) + "\n")
    print(json.dumps(figures))

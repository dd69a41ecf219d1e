"""The only place that knows about multiple processes.

The trainer talks to a `Reducer`: gradients are averaged through the learner's gradient hook,
normaliser sums and evaluation figures through `sum_stats` / `mean`. A single process uses
`LocalReducer`, which leaves everything as it is.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np
import torch


class Reducer(Protocol):
    rank: int
    world_size: int

    def average_gradients(self, params: Sequence[torch.Tensor]) -> None: ...

    def sum_stats(self, stats: np.ndarray) -> np.ndarray: ...

    def mean(self, value: float) -> float: ...


class LocalReducer:
    """One process: nothing to reduce."""

    rank = 0
    world_size = 1

    def average_gradients(self, params: Sequence[torch.Tensor]) -> None:
        return None

    def sum_stats(self, stats: np.ndarray) -> np.ndarray:
        return stats

    def mean(self, value: float) -> float:
        return value

"""A `compute_terminated` that the sampler may call on a whole batch.

Some envs answer a batch with one scalar. That is fine for a continuing task whose answer is
always the same (Fetch returns False), and wrong for a reduction over the whole batch (a norm
without an axis), which marks every row alike. The trainer finds out at start-up
(`envs.probes.probe_terminated`); a `HerSampler` built by hand gets the same check here, on
its first scalar answer, instead of spreading that answer over the batch unchecked.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

TerminatedFn = Callable[[np.ndarray, np.ndarray, Any], Any]


class BatchTerminated:
    """`fn` called on batches [B, goal_dim] -> flags [B].

    The first scalar answer is checked on a mixed batch: the sampled goals with half the
    rows made to reach their goal. If each row's own call agrees with the batch call, the
    scalar is a constant and is spread over later batches; otherwise `fn` is called row by
    row from then on and `warning` says so."""

    def __init__(self, fn: TerminatedFn) -> None:
        self.fn = fn
        self.rowwise = False
        self.checked = False
        self.warning: str | None = None

    def __call__(self, achieved: np.ndarray, desired: np.ndarray, info: Any) -> np.ndarray:
        rows = achieved.shape[0]
        if self.rowwise:
            return self._by_row(achieved, desired, info)
        done = np.asarray(self.fn(achieved, desired, info), np.bool_)
        if done.shape == (rows,):
            return done
        if done.size != 1:
            raise ValueError(
                f"compute_terminated returned shape {done.shape} for a batch of {rows} goals; it "
                f"must return one flag per row, shape ({rows},)"
            )
        if not self.checked:
            self.checked = True
            if self._contradicted(achieved, desired, info):
                self.rowwise = True
                self.warning = (
                    f"compute_terminated returned one scalar for a batch of {rows} goals and "
                    "its rows disagree with it: it is not vectorised, so it is called once "
                    "per row (slow); reduce with axis=-1 to fix"
                )
                return self._by_row(achieved, desired, info)
        return np.full(rows, bool(done.reshape(())))

    def _contradicted(self, achieved: np.ndarray, desired: np.ndarray, info: Any) -> bool:
        """Whether rows of a batch where half reach their goal disagree with its scalar."""
        mixed = achieved.copy()
        half = max(1, achieved.shape[0] // 2)
        mixed[:half] = desired[:half]
        whole = bool(np.asarray(self.fn(mixed, desired, info)).reshape(()))
        return bool((self._by_row(mixed, desired, info) != whole).any())

    def _by_row(self, achieved: np.ndarray, desired: np.ndarray, info: Any) -> np.ndarray:
        pairs = zip(achieved, desired, strict=True)
        return np.array([bool(np.asarray(self.fn(a, d, info)).reshape(-1)[0]) for a, d in pairs])

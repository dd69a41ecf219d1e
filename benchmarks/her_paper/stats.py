"""Statistics of the HER-paper figures: interval estimates, the verdict rule, the budget an
inconclusive finding would need.

Scores are final eval success rates, one matrix `[runs, tasks]` per method. Interval estimates
are stratified-bootstrap 95% percentile CIs (Agarwal et al., "Deep RL at the edge of the
statistical precipice", NeurIPS 2021): runs are resampled with replacement within each task.
They come from `rliable` (the benchmark-only extra `[bench]`); where it is not installed (CI
installs `[dev]` only) the same bootstrap runs in numpy, and `BACKEND` says which one ran.

A run's score is itself a success rate over a few eval episodes (100 for final_success_100,
10 for one periodic eval), so with 2 or 3 runs the run bootstrap alone gives CIs no wider than
the runs' spread, which can be a point when two runs score alike. Given `trials`, the episodes
behind each score, the bootstrap is two-level (numpy; rliable has no such option): it draws
runs as above, then each drawn run's score as Binomial(trials, score) / trials, so the CI holds
the eval noise of each run as well. With many runs this counts that noise twice (the runs'
spread already holds it): the CIs err wide, never narrow.

The verdict rule (docs/reproduction.md): a claim "A beats B" is
- **confirmed** when A's CI lies wholly above B's (A.lo > B.hi),
- **refuted** when it lies wholly below (A.hi < B.lo),
- **inconclusive** when the two CIs overlap.
A finding of several claims is refuted if any claim is, confirmed if all are, else inconclusive.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Literal

import numpy as np

Verdict = Literal["confirmed", "refuted", "inconclusive"]
Statistic = Callable[[np.ndarray], np.ndarray]
CONFIDENCE = 0.95
MIN_GAP = 0.05
"""A point-estimate gap below this (half an eval step of 10 episodes) is treated as none."""

try:  # the benchmark extra; CI runs the numpy bootstrap below instead
    from rliable import library as _rly

    BACKEND = "rliable"
except ImportError:  # pragma: no cover - depends on the install
    _rly = None
    BACKEND = "numpy"


@dataclass(frozen=True)
class Estimate:
    """A point estimate and its 95% CI."""

    point: float
    lo: float
    hi: float

    @property
    def half_width(self) -> float:
        return (self.hi - self.lo) / 2

    def as_dict(self) -> dict[str, float]:
        return {k: round(v, 4) for k, v in asdict(self).items()}


def iqm(scores: np.ndarray) -> float:
    """Interquartile mean of all runs x tasks: the mean of the middle 50% (scipy's
    trim_mean(0.25), as rliable; with fewer than 4 runs nothing is trimmed)."""
    flat = np.sort(np.asarray(scores, float).ravel())
    cut = int(0.25 * flat.size)
    return float(flat[cut : flat.size - cut].mean())


def aggregates(scores: np.ndarray) -> np.ndarray:
    """[IQM, mean] of a [runs, tasks] score matrix (the statistic the bootstrap resamples)."""
    return np.array([iqm(scores), float(np.mean(scores))])


def interval_estimates(
    scores: dict[str, np.ndarray],
    statistic: Statistic,
    reps: int = 2000,
    seed: int = 0,
    trials: dict[str, np.ndarray] | None = None,
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per method: (point estimates [S], CIs [2, S]) of `statistic` on its [runs, tasks]
    matrix, by stratified bootstrap with `reps` resamples; with `trials` (the eval episodes
    behind each score, same shapes; 0 for a score taken as exact), two-level (module
    docstring)."""
    if trials is not None:
        # A generator per method, seeded by its name: its CI depends on its own runs only, not
        # on which other methods (or how many of their runs) share the summary.
        return {
            k: _numpy_bootstrap(
                np.asarray(v, float),
                statistic,
                reps,
                np.random.default_rng([seed, *k.encode()]),
                trials[k],
            )
            for k, v in scores.items()
        }
    if _rly is not None:
        np.random.seed(seed)  # rliable's bootstrap draws from numpy's global generator
        points, cis = _rly.get_interval_estimates(
            {k: np.asarray(v, float) for k, v in scores.items()}, statistic, reps=reps
        )
        return {k: (np.atleast_1d(points[k]), np.atleast_2d(cis[k].T).T) for k in scores}
    rng = np.random.default_rng(seed)
    return {
        k: _numpy_bootstrap(np.asarray(v, float), statistic, reps, rng) for k, v in scores.items()
    }


def _numpy_bootstrap(
    scores: np.ndarray,
    statistic: Statistic,
    reps: int,
    rng: np.random.Generator,
    trials: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    runs, tasks = scores.shape
    # Stratified: each task's runs are resampled on their own, then the statistic is taken.
    rows = rng.integers(0, runs, size=(reps, runs, tasks))
    resampled = np.take_along_axis(scores[None], rows, axis=1)
    if trials is not None:
        n = np.take_along_axis(np.broadcast_to(trials, scores.shape)[None], rows, axis=1)
        n = n.astype(np.int64)
        if ((scores < 0) | (scores > 1)).any():
            raise ValueError("a two-level bootstrap needs success rates in [0, 1] as scores")
        drawn = rng.binomial(np.maximum(n, 1), resampled) / np.maximum(n, 1)
        resampled = np.where(n > 0, drawn, resampled)
    stats = np.stack([np.atleast_1d(statistic(r)) for r in resampled])
    tail = 100 * (1 - CONFIDENCE) / 2
    cis = np.percentile(stats, [tail, 100 - tail], axis=0)
    return np.atleast_1d(statistic(scores)), cis


def final_estimates(
    scores: dict[str, np.ndarray],
    reps: int = 2000,
    seed: int = 0,
    trials: dict[str, np.ndarray] | None = None,
) -> dict[str, dict[str, Estimate]]:
    """Per method: {"iqm": Estimate, "mean": Estimate} of its final success (two-level with
    `trials`, `interval_estimates`)."""
    out = {}
    estimates = interval_estimates(scores, aggregates, reps, seed, trials)
    for name, (points, cis) in estimates.items():
        out[name] = {
            stat: Estimate(float(points[i]), float(cis[0, i]), float(cis[1, i]))
            for i, stat in enumerate(("iqm", "mean"))
        }
    return out


def performance_profile(
    scores: dict[str, np.ndarray], taus: np.ndarray, reps: int = 2000, seed: int = 0
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per method: the fraction of runs whose score exceeds each tau, with CIs [2, len(taus)]
    (rliable's run-score distribution, by the same bootstrap)."""
    return interval_estimates(
        scores, lambda s: np.array([np.mean(s > t) for t in taus]), reps, seed
    )


def verdict(better: Estimate, worse: Estimate) -> Verdict:
    """The rule for one claim "`better` beats `worse`" (module docstring)."""
    if better.lo > worse.hi:
        return "confirmed"
    if better.hi < worse.lo:
        return "refuted"
    return "inconclusive"


def combine(verdicts: Sequence[Verdict]) -> Verdict:
    """A finding's verdict from its claims': any refuted -> refuted; all confirmed ->
    confirmed; otherwise inconclusive."""
    if not verdicts:
        raise ValueError("a finding needs at least one claim to judge")
    if "refuted" in verdicts:
        return "refuted"
    return "confirmed" if all(v == "confirmed" for v in verdicts) else "inconclusive"


def reference_verdict(ours: Estimate, reference: float, tolerance: float) -> Verdict:
    """Against a published number: confirmed when our whole CI lies at or above
    `reference - tolerance`, refuted when it lies wholly below it, inconclusive otherwise."""
    if ours.lo >= reference - tolerance:
        return "confirmed"
    if ours.hi < reference - tolerance:
        return "refuted"
    return "inconclusive"


@dataclass(frozen=True)
class Needed:
    """What an inconclusive claim would need: env steps per run and runs per method."""

    env_steps: int
    seeds: int
    basis: str


def needed_budget(
    better: Estimate, worse: Estimate, seeds: int, env_steps: int, full_steps: int
) -> Needed:
    """The budget estimate of an inconclusive claim (docs/reproduction.md):
    - a gap of at least MIN_GAP between the point estimates, either way: CI half-widths
      shrink as 1/sqrt(runs), so the CIs separate (confirming the claim if the gap is in its
      direction, refuting it if not) at the same env steps with about
      seeds * ((hw_A + hw_B) / |gap|)^2 runs per method;
    - no such gap (both methods still at the same level, e.g. chance): more seeds cannot
      help; the runs need more env steps, `full_steps` (the figure's planned budget,
      2x the steps the recipe needs for 0.9 success), with the seeds run so far."""
    gap = better.point - worse.point
    if abs(gap) >= MIN_GAP:
        ratio = (better.half_width + worse.half_width) / abs(gap)
        runs = math.ceil(round(seeds * ratio**2, 6))  # round: 12.000000001 is 12 runs
        lean = "for" if gap > 0 else "against"
        basis = f"gap {gap:+.2f} ({lean} the claim): CI width ~ 1/sqrt(runs)"
        return Needed(env_steps, max(runs, seeds + 1), basis)
    steps = max(full_steps, env_steps)
    return Needed(steps, seeds, f"gap {gap:+.2f} under {MIN_GAP}: more env steps, not seeds")

"""When a run may start: with `--until`, a run starts only if it is expected to finish, final
100-episode eval included, before that time, so a sitting of known length leaves no
half-finished run behind.

The expected time of a run is its env steps still to train divided by the speed of the
finished runs of its kind (task, recipe, budget and workers) in the same results folder: the
median `env_steps_per_s` of their markers, copies shared between figures counted once, plus
their median final-eval seconds.
Those speeds were measured the way the next run will be trained (same recipe, same machine,
the same number of runs side by side) unless the machine changed; `--rate` gives the speed
where a task has no finished run yet, or overrides a stale one.
"""

from __future__ import annotations

import re
import statistics
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from datetime import datetime, timedelta
from pathlib import Path
from typing import TYPE_CHECKING, Literal

from benchmarks.her_paper import markers

if TYPE_CHECKING:
    from benchmarks.her_paper.runner import Run


def parse_until(text: str, now: datetime | None = None) -> float:
    """`--until` as a Unix time. Accepts HH:MM (local time, today), +90m / +2h (from now),
    or an ISO date and time (2026-12-18T06:30); a time already past is refused."""
    now = now or datetime.now()
    relative = re.fullmatch(r"\+(\d+(?:\.\d+)?)([mh])", text.strip())
    try:
        if relative:
            amount, unit = float(relative[1]), relative[2]
            at = now + timedelta(minutes=amount * (60 if unit == "h" else 1))
        elif re.fullmatch(r"\d{1,2}:\d{2}", text.strip()):
            hour, minute = map(int, text.split(":"))
            at = now.replace(hour=hour, minute=minute, second=0, microsecond=0)
        else:
            at = datetime.fromisoformat(text)
    except ValueError:
        raise SystemExit(
            f"--until {text!r} is not a time; give HH:MM, +90m, +2h or 2026-12-18T06:30"
        ) from None
    if at <= now:
        raise SystemExit(
            f"--until {text} is already past ({now:%H:%M} now); give a later time, or a date "
            "and time such as 2026-12-18T06:30"
        )
    return at.timestamp()


SPAN_MIN_SECONDS = 600.0
"""A run that spans sittings starts only with at least this long left: each part costs a
start-up and a checkpoint write of every rank, and a few minutes would be mostly those."""

Kind = tuple[str | None, ...]
"""What a run's speed depends on, from its arguments: task, recipe, budget, workers."""


def kind(args: Sequence[str]) -> Kind:
    def value(flag: str) -> str | None:
        return args[args.index(flag) + 1] if flag in args else None

    return (value("--env"), value("--preset"), value("--total-steps"), value("--workers"))


def describe(k: Kind) -> str:
    env, preset, steps, workers = k
    return f"{env} on {preset or 'its own preset'}, {steps} steps" + (
        f", {workers} workers" if workers else ""
    )


@dataclass(frozen=True)
class Speed:
    env_steps_per_s: float
    eval_seconds: float
    runs: int
    """How many finished runs the figures come from (0: given by --rate; -1: the run's own)."""


def speeds(results: Path) -> dict[Kind, Speed]:
    """Per kind of run: the median speed and final-eval seconds of the finished runs under
    `results` (each figure's folder), copies shared from another figure left out."""
    rates: dict[Kind, list[float]] = {}
    evals: dict[Kind, list[float]] = {}
    for path in sorted(results.glob(f"*/*{markers.SUFFIX}")):
        marker = markers.read(path)
        if marker.get("shared_from") or not marker.get("env_steps_per_s"):
            continue
        k = kind(marker.get("args") or [])
        rates.setdefault(k, []).append(float(marker["env_steps_per_s"]))
        evals.setdefault(k, []).append(float(marker.get("final_eval_seconds", 0.0)))
    return {
        k: Speed(statistics.median(r), statistics.median(evals[k]), len(r))
        for k, r in rates.items()
    }


def own_speed(run_dir: Path) -> Speed | None:
    """A partial run's env steps per second so far (its progress.csv's last row; the wall clock
    continues across resumes), with `runs` -1; None before its first epoch."""
    try:
        row = markers.last_progress(run_dir)
    except OSError:
        return None
    if row is None or float(row["wall_seconds"]) <= 0:
        return None
    return Speed(float(row["env_steps"]) / float(row["wall_seconds"]), 0.0, -1)


def steps_done(run_dir: Path) -> int:
    """Env steps a partial run has behind it: its progress.csv's last row (0 if none)."""
    try:
        return markers.progress_steps(run_dir) or 0
    except OSError:
        return 0


def planned_speed(run: Run, speeds: dict[Kind, Speed]) -> Speed | None:
    """The speed `run` is planned at: its kind's, else its own so far (a partial run that
    has spanned sittings), else None."""
    return speeds.get(kind(run.args)) or own_speed(run.run_dir)


def needed_seconds(run: Run, steps_left: int, speeds: dict[Kind, Speed]) -> float | None:
    """Seconds `run` needs for `steps_left` env steps and its final eval (None: no speed)."""
    speed = planned_speed(run, speeds)
    return None if speed is None else steps_left / speed.env_steps_per_s + speed.eval_seconds


@dataclass(frozen=True)
class Deadline:
    at: float
    """Unix time by which every started run should be finished."""
    speeds: dict[Kind, Speed]
    results: Path | None = None
    """Set by `filling`: the results folder that `refreshed` reads again."""

    def refreshed(self) -> Deadline:
        """This deadline with the speeds of the runs finished since (`filling` only), so a
        kind's first run to finish in a sitting plans the rest of it instead of `--rate`."""
        if self.results is None:
            return self
        return replace(self, speeds={**self.speeds, **speeds(self.results)})

    @classmethod
    def of(cls, at: float, results: Path, rate: float | None, runs: Sequence[Run]) -> Deadline:
        """The deadline with the speed of each kind of run in `runs`: from finished runs of
        that kind, or `rate`; a kind without a speed is refused in one line."""
        known = speeds(results)
        kinds = {kind(r.args) for r in runs}
        if rate is not None:
            known = {k: Speed(rate, known[k].eval_seconds if k in known else 0.0, 0) for k in kinds}
        spanned = {kind(r.args) for r in runs if own_speed(r.run_dir)}  # partial: their own
        missing = sorted(describe(k) for k in kinds - set(known) - spanned)
        if missing:
            raise SystemExit(
                f"--until needs a speed: no finished run of {'; '.join(missing)} in {results}; "
                "give --rate ENV_STEPS_PER_S (e.g. --rate 230)"
            )
        return cls(at, {k: known[k] for k in kinds})

    @classmethod
    def filling(cls, at: float, results: Path, rate: float | None, runs: Sequence[Run]) -> Deadline:
        """The deadline for a queue of many kinds (`matrix`): the finished runs' speed where a
        kind has one, `rate` only for the kinds that have none (without it, their runs wait
        for a later sitting rather than stop the queue)."""
        known = speeds(results)
        kinds = {kind(r.args) for r in runs}
        if rate is not None:
            known = {**{k: Speed(rate, 0.0, 0) for k in kinds}, **known}
        return cls(at, {k: known[k] for k in kinds if k in known}, results)

    def decide(
        self, run: Run, steps_left: int, opened: float, span: bool, now: float | None = None
    ) -> tuple[Literal["start", "span", "later"], str]:
        """Start `run` now (it fits), start it to be stopped at the deadline ("span": with
        `span`, a run longer than the whole sitting, from `opened` to the deadline), or leave
        it for a later sitting; with the line that says why."""
        now = time.time() if now is None else now
        fits, why = self.fits(run, steps_left, now)
        if fits:
            return "start", why
        need = needed_seconds(run, steps_left, self.speeds)
        long = need is not None and need > self.at - opened
        if span and long and self.at - now >= SPAN_MIN_SECONDS:
            return "span", f"{why}; longer than the sitting: stopped at --until, resumed next"
        return "later", why

    def fits(self, run: Run, steps_left: int, now: float | None = None) -> tuple[bool, str]:
        """Whether `run` with `steps_left` env steps to go would finish in time, and a line
        saying how long it needs and how long is left."""
        now = time.time() if now is None else now
        speed = planned_speed(run, self.speeds)
        need = needed_seconds(run, steps_left, self.speeds)
        if speed is None or need is None:
            return False, (
                f"no finished run of {describe(kind(run.args))} to plan with; "
                "give --rate ENV_STEPS_PER_S"
            )
        left = self.at - now
        source = {0: "--rate", -1: "its own so far"}.get(
            speed.runs, f"median of {speed.runs} finished runs"
        )
        why = (
            f"needs ~{need / 60:.0f} min ({steps_left:,} steps at "
            f"{speed.env_steps_per_s:.0f}/s, {source}), {max(left, 0) / 60:.0f} min left"
        )
        return need <= left, why

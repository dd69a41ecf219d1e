"""When a run may start: with `--until`, a run starts only if it is expected to finish, final
100-episode eval included, before that time, so a sitting of known length leaves no
half-finished run behind (issue 24).

The expected time of a run is its env steps still to train divided by the speed of the
finished runs of its task in the same results folder (the median `env_steps_per_s` of their
markers, copies shared between figures counted once), plus their median final-eval seconds.
Those speeds were measured the way the next run will be trained (same recipe, same machine,
the same number of runs side by side) unless the machine changed; `--rate` gives the speed
where a task has no finished run yet, or overrides a stale one.
"""

from __future__ import annotations

import csv
import json
import re
import statistics
import time
from dataclasses import dataclass
from datetime import datetime, timedelta
from pathlib import Path

SUFFIX = ".done.json"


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


@dataclass(frozen=True)
class Speed:
    env_steps_per_s: float
    eval_seconds: float
    runs: int
    """How many finished runs the figures come from (0: given by --rate)."""


def speeds(results: Path) -> dict[str, Speed]:
    """Per task: the median speed and final-eval seconds of the finished runs under `results`
    (each figure's folder), copies shared from another figure left out."""
    rates: dict[str, list[float]] = {}
    evals: dict[str, list[float]] = {}
    for path in sorted(results.glob(f"*/*{SUFFIX}")):
        marker = json.loads(path.read_text())
        args = marker.get("args") or []
        if marker.get("shared_from") or not marker.get("env_steps_per_s") or "--env" not in args:
            continue
        env = args[args.index("--env") + 1]
        rates.setdefault(env, []).append(float(marker["env_steps_per_s"]))
        evals.setdefault(env, []).append(float(marker.get("final_eval_seconds", 0.0)))
    return {
        env: Speed(statistics.median(r), statistics.median(evals[env]), len(r))
        for env, r in rates.items()
    }


def steps_done(run_dir: Path) -> int:
    """Env steps a partial run has behind it: its progress.csv's last row (0 if none)."""
    try:
        with open(run_dir / "progress.csv", newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError:
        return 0
    return int(float(rows[-1]["env_steps"])) if rows else 0


@dataclass(frozen=True)
class Deadline:
    at: float
    """Unix time by which every started run should be finished."""
    speeds: dict[str, Speed]

    @classmethod
    def of(cls, at: float, results: Path, rate: float | None, envs: set[str]) -> Deadline:
        """The deadline with each task's speed; a task without one is refused in one line."""
        known = speeds(results)
        if rate is not None:
            eval_s = {e: known[e].eval_seconds if e in known else 0.0 for e in envs}
            known = {e: Speed(rate, eval_s[e], 0) for e in envs}
        missing = sorted(envs - set(known))
        if missing:
            raise SystemExit(
                f"--until needs a speed for {' '.join(missing)}: no finished run of it in "
                f"{results}; give --rate ENV_STEPS_PER_S (e.g. --rate 230)"
            )
        return cls(at, known)

    def expected_seconds(self, env: str, steps_left: int) -> float:
        speed = self.speeds[env]
        return steps_left / speed.env_steps_per_s + speed.eval_seconds

    def fits(self, env: str, steps_left: int, now: float | None = None) -> tuple[bool, str]:
        """Whether a run with `steps_left` env steps to go would finish in time, and a line
        saying how long it needs and how long is left."""
        now = time.time() if now is None else now
        need, left = self.expected_seconds(env, steps_left), self.at - now
        speed = self.speeds[env]
        source = f"median of {speed.runs} finished runs" if speed.runs else "--rate"
        why = (
            f"needs ~{need / 60:.0f} min ({steps_left:,} steps at "
            f"{speed.env_steps_per_s:.0f}/s, {source}), {max(left, 0) / 60:.0f} min left"
        )
        return need <= left, why

"""What the completion markers of finished runs gain after training: the final policy's score
on 100 fresh episodes, and runs shared between figures.

- **Final score.** The periodic eval has 10 episodes, so a run's last eval moves in steps of
  0.1 and varies from one epoch to the next. `score` evaluates the final policy (the last
  epoch's checkpoint) with `hindsight eval` on `EPISODES` episodes from one fixed seed, the
  same episodes for every run, and the marker keeps it as `final_success_100`. `finish` does
  it for every run it marks; `backfill` does it for markers written without it, as long as
  the run's directory still holds the checkpoint of the marked epoch.
- **Sharing.** A run is the same training wherever it is planned: figures that plan a run
  with the complete arguments of a finished run of another figure (same results folder) get
  a copy of its CSV and marker, with `shared_from` naming the original, instead of training
  it again (e.g. Fig 6's future-k4 and Fig 5's her-sparse are multi_goal's her-future-k4).
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from benchmarks.common import evaluate

if TYPE_CHECKING:
    from benchmarks.her_paper.runner import Run

EPISODES = 100
EVAL_SEED = 12345
"""The eval episodes' seed: every run's final policy meets the same 100 episodes."""
SCORE = "final_success_100"
SUFFIX = ".done.json"


def read(path: Path) -> dict[str, Any]:
    data: dict[str, Any] = json.loads(path.read_text())
    return data


def write(path: Path, data: dict[str, Any]) -> None:
    """Replace a marker in one step: a kill while writing leaves the old one, never half."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=1) + "\n")
    os.replace(tmp, path)


def score(run_dir: Path) -> dict[str, Any]:
    """The final policy's success on EPISODES episodes, as marker fields."""
    start = time.perf_counter()
    figures = evaluate(run_dir, EPISODES, EVAL_SEED)
    return {
        SCORE: round(float(figures["success_rate"]), 4),
        "final_eval_episodes": EPISODES,
        "final_eval_seed": EVAL_SEED,
        "final_eval_seconds": round(time.perf_counter() - start, 1),
    }


def score_or_none(run_dir: Path) -> dict[str, Any]:
    """`score`, or no fields (and a line saying why) if the evaluation failed: the marker is
    still written, and `backfill` tries again at the next report."""
    try:
        return score(run_dir)
    except (subprocess.CalledProcessError, OSError, ValueError) as exc:
        why = getattr(exc, "stderr", None) or exc
        print(f"final eval of {run_dir} failed, marked without {SCORE}: {why}", flush=True)
        return {}


def origin(run: Run) -> tuple[Path, Path]:
    """(marker, run directory) of the run's training: its own, or the shared original's."""
    name = read(run.marker).get("shared_from")
    if not name:
        return run.marker, run.run_dir
    return run.csv.parent.parent / f"{name}{SUFFIX}", run.run_dir.parent.parent / name


def backfill(runs: Sequence[Run]) -> int:
    """Score every finished run whose marker lacks SCORE (a shared run through its original,
    whose marker gets the score too); returns how many were scored. Runs whose checkpoint is
    gone, or is of another epoch than the marker's, are left as they are, with a line why."""
    done = 0
    for run in runs:
        mine = _read_or_empty(run.marker)
        if not mine or SCORE in mine:
            continue
        marker, run_dir = origin(run)
        theirs = _read_or_empty(marker) if marker != run.marker else {}
        fields = {k: v for k, v in theirs.items() if k == SCORE or k.startswith("final_eval")}
        if SCORE not in fields:
            fields = _score_if_final(run, _marked_steps(run, mine), run_dir)
            if not fields:
                continue
            if theirs:
                write(marker, {**theirs, **fields})
        write(run.marker, {**mine, **fields})
        print(f"scored  {run.marker.name}: {fields[SCORE]:.2f} on {EPISODES} episodes", flush=True)
        done += 1
    return done


def _marked_steps(run: Run, marker: dict[str, Any]) -> int | None:
    """The env steps the marker was written at (those of its CSV's last row if it says none)."""
    if "env_steps" in marker:
        return int(marker["env_steps"])
    with open(run.csv, newline="") as f:
        rows = list(csv.DictReader(f))
    return int(float(rows[-1]["env_steps"])) if rows else None


def _read_or_empty(path: Path) -> dict[str, Any]:
    return read(path) if path.exists() else {}


def last_progress(run_dir: Path) -> dict[str, str] | None:
    """The last row of a run directory's progress.csv (None: no rows)."""
    with open(run_dir / "progress.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return rows[-1] if rows else None


def progress_steps(run_dir: Path) -> int | None:
    """The env steps of the last row of a run directory's progress.csv (None: no rows)."""
    row = last_progress(run_dir)
    return int(float(row["env_steps"])) if row else None


def _score_if_final(run: Run, env_steps: int | None, run_dir: Path) -> dict[str, Any]:
    """`score_or_none` of `run_dir` if its checkpoint is the policy marked at `env_steps`;
    else no fields and a line why."""
    why = None
    if not (run_dir / "checkpoint.pt").exists() or not (run_dir / "progress.csv").exists():
        why = f"{run_dir} holds no checkpoint.pt and progress.csv"
    else:
        last = progress_steps(run_dir)
        if last != env_steps:  # the checkpoint is saved right after each epoch's progress row
            why = f"its last epoch is at {last} env steps, the marker's at {env_steps}"
    if why:
        print(f"not scored: {run.marker.name}: {why}", flush=True)
        return {}
    return score_or_none(run_dir)


def finished_elsewhere(runs: Sequence[Run]) -> dict[tuple[str, ...], Path]:
    """Markers with a CSV in the results folder of `runs`, outside their own figure folders,
    by args (an original before its copies, then by path)."""
    if not runs:
        return {}
    own = {r.csv.parent for r in runs}
    paths = sorted(runs[0].csv.parent.parent.glob(f"*/*{SUFFIX}"))
    markers = [(p, read(p)) for p in paths if p.parent not in own and _csv_of(p).exists()]
    found: dict[tuple[str, ...], Path] = {}
    for path, data in sorted(markers, key=lambda m: "shared_from" in m[1]):
        found.setdefault(tuple(data.get("args") or ()), path)
    return found


def _csv_of(marker: Path) -> Path:
    return marker.with_name(marker.name.removesuffix(SUFFIX) + ".csv")


def share(run: Run, source: Path) -> str:
    """Copy the finished run `source` (a marker) into `run`'s place: CSV first, marker last;
    returns the name of the original training, `figure/stem`."""
    data = read(source)
    name = data.get("shared_from") or f"{source.parent.name}/{source.name.removesuffix(SUFFIX)}"
    run.csv.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(_csv_of(source), run.csv)
    write(run.marker, {**data, "shared_from": name})
    return str(name)


def share_finished(runs: Sequence[Run]) -> list[Run]:
    """Share every run of `runs` that has neither a marker nor a checkpoint of its own (a
    partial run finishes its own training) and whose arguments a finished run elsewhere has;
    returns those runs."""
    sources = finished_elsewhere(runs)
    shared = []
    for run in runs:
        source = sources.get(tuple(run.args))
        if source is None or run.marker.exists() or (run.run_dir / "checkpoint.pt").exists():
            continue
        print(f"shared  {run.csv.stem} from {share(run, source)}", flush=True)
        shared.append(run)
    return shared

"""Shared machinery of the HER-paper figures: the run matrix, a resumable pool of `hindsight
train` processes, one CSV and one completion marker per run.

Every run is its own `python -m hindsight train` process (at most `--jobs` at once), so a crash
loses one run. Layout:

    <out>/<figure>/<env>__<variant>__s<seed>.csv        eval curve (env steps, wall seconds)
    <out>/<figure>/<env>__<variant>__s<seed>.done.json  completion marker (args, steps, speed)
    <out>/<figure>_summary.json, <figure>_*.png         statistics, verdicts, plots (report.py)
    <runs>/<figure>/<env>__<variant>__s<seed>/          the run directory (git-ignored)

Resuming: a rerun of the same command skips every run with a marker, continues every run whose
directory holds a checkpoint with `hindsight train --resume` (runs save their replay storage,
so a resumed run continues bit for bit), and starts the rest. A marker or a partial run made
with other arguments stops the command with a one-line error rather than mixing budgets.
With `--until TIME` a run starts only if it is expected to finish before TIME
(`schedule.Deadline`), so a sitting of known length leaves no half-finished run.

Before a run starts, a finished run of another figure with the same complete arguments is
looked for; if there is one its CSV and marker are copied instead (`markers.share_finished`).
Every marker gets the final policy's success on 100 fresh episodes (`markers.score`).
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Literal

from benchmarks.common import known_train_config, train_command
from benchmarks.her_paper import markers, schedule

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "benchmarks" / "results" / "her_paper"
RUNS = ROOT / "runs" / "her_paper"
PRESETS = {
    "FetchPush-v4": "fetch-push",
    "FetchPickAndPlace-v4": "fetch-pickandplace-grasp",
    "FetchSlide-v4": "fetch-slide",
    "FetchReach-v4": "fetch-reach",
}
"""The default recipe per task: the `fetch-push` preset family."""
CSV_COLUMNS = ("env_steps", "epoch", "wall_seconds", "eval_success_rate", "train_success_rate")
PLANNED = "planned_args.json"
State = Literal["done", "partial", "new"]


@dataclass(frozen=True)
class Variant:
    """One curve of a figure: a label and the `hindsight train` arguments that make it."""

    name: str
    args: tuple[str, ...]


@dataclass(frozen=True)
class Run:
    env: str
    variant: str
    seed: int
    args: tuple[str, ...]
    """The complete `hindsight train` arguments, less --out."""
    csv: Path
    run_dir: Path

    @property
    def marker(self) -> Path:
        return self.csv.with_suffix(".done.json")

    @property
    def total_steps(self) -> int:
        return int(self.args[self.args.index("--total-steps") + 1])

    @cached_property
    def cores(self) -> int:
        """Resolved once: the runner asks at every poll, and resolving the arguments the way
        `hindsight train` does costs about 0.14 s of CPU, taken from the runs it trains."""
        return cores(self.args)


def cores(args: Sequence[str]) -> int:
    """Cores a run keeps busy: its ranks (`workers`) times each one's torch threads, as
    `hindsight train` resolves the arguments (preset, flags, --set); without a config this
    version can read, the flags alone (--workers, the last `--set torch_threads=N`)."""
    config = known_train_config(args)
    if config is not None:
        return config.workers * config.torch_threads
    args = list(args)
    ranks = int(args[args.index("--workers") + 1]) if "--workers" in args else 1
    threads = [int(a.partition("=")[2]) for a in args if a.startswith("torch_threads=")]
    return ranks * (threads[-1] if threads else 1)


PINNED = (
    *("--set", "collect_mode=sync"),
    *("--set", "exploration.random_steps=0"),
    *("--set", "precision=fp32"),
)
"""What every paper run fixes whatever its preset says, so that all runs of a figure learn the
same way on any machine: collection in the learner's own process (two runs already share the
two cores, and an actor process acts one cycle stale), the paper's own exploration noise from
the first step (no random first steps), and fp32 updates (bf16 exists on some CPUs only). The
committed runs were all made so, some before a preset changed the setting; their markers carry
the flags, which is what lets the runner find them."""


def run_args(
    env: str, variant: Variant, seed: int, steps: int, preset: str | None, extra: Sequence[str]
) -> tuple[str, ...]:
    """Preset first, then the task, seed and budget, the shared extras, the variant last."""
    name = preset or PRESETS.get(env)
    head = ["--preset", name] if name else []
    fixed = ["--env", env, "--seed", str(seed), "--total-steps", str(steps)]
    exact = ["--set", "save_storage=true", "--set", "torch_threads=1", *PINNED]
    exact += ["--progress", "lines"]
    return (*head, *fixed, *exact, *extra, *variant.args)


def plan(
    figure: str,
    budgets: dict[str, int],
    variants: Sequence[Variant],
    seeds: int,
    preset: str | None,
    extra: Sequence[str],
    out: Path = RESULTS,
    runs: Path = RUNS,
) -> list[Run]:
    """Every run of a figure: tasks (budget per task) x variants x seeds 1..`seeds`."""
    planned = []
    for env, steps in budgets.items():
        for variant in variants:
            for seed in range(1, seeds + 1):
                stem = f"{env}__{variant.name}__s{seed}"
                args = run_args(env, variant, seed, steps, preset, extra)
                planned.append(
                    Run(
                        env,
                        variant.name,
                        seed,
                        args,
                        out / figure / f"{stem}.csv",
                        runs / figure / stem,
                    )
                )
    return planned


def state(run: Run) -> State:
    """done (marker), partial (a checkpoint to resume) or new; refuses another budget's files."""
    if run.marker.exists():
        saved = json.loads(run.marker.read_text()).get("args")
        _same_args(run, saved, run.marker)
        return "done"
    planned = run.run_dir / PLANNED
    if (run.run_dir / "checkpoint.pt").exists() and planned.exists():
        _same_args(run, json.loads(planned.read_text()), planned)
        return "partial"
    return "new"


def _same_args(run: Run, saved: list[str] | None, where: Path) -> None:
    if saved != list(run.args):
        raise SystemExit(
            f"{where} was made with other arguments ({' '.join(map(str, saved or []))}); rerun "
            "with the flags it was made with, or give another --out / --runs, or delete it"
        )


RESUME_WORDS = ["-m", "hindsight", "train", "--resume"]
"""The words after the interpreter in `launch`'s resume command (counted by `resumes`)."""


def launch(run: Run) -> subprocess.Popen[bytes]:
    """Start (or, with a checkpoint, resume) one run; output appends to RUN_DIR/train.log."""
    if state(run) == "partial":
        cmd = [sys.executable, *RESUME_WORDS, str(run.run_dir)]
        cmd += ["--total-steps", str(run.total_steps)]
    else:
        shutil.rmtree(run.run_dir, ignore_errors=True)
        run.run_dir.mkdir(parents=True)
        (run.run_dir / PLANNED).write_text(json.dumps(list(run.args)))
        cmd = train_command(run.run_dir, run.args)
    with open(run.run_dir / "train.log", "ab") as log:
        log.write((" ".join(cmd) + "\n").encode())
        return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)


def finish(run: Run) -> dict[str, object]:
    """Copy the run's eval curve to its CSV, score its final policy on 100 episodes, then write
    its marker (last: a kill before it leaves an unmarked run that the next rerun resumes, with
    nothing left to train, never a marker without a CSV)."""
    with open(run.run_dir / "progress.csv", newline="") as f:
        rows = [{k: r[k] for k in CSV_COLUMNS} for r in csv.DictReader(f)]
    if not rows:
        raise SystemExit(f"{run.run_dir}/progress.csv has no rows; see its train.log")
    run.csv.parent.mkdir(parents=True, exist_ok=True)
    with open(run.csv, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=CSV_COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    last = rows[-1]
    steps, wall = int(float(last["env_steps"])), float(last["wall_seconds"])
    log = (run.run_dir / "train.log").read_text(errors="replace")
    marker = {
        "args": list(run.args),
        "env_steps": steps,
        "wall_seconds": round(wall, 1),
        "env_steps_per_s": round(steps / wall, 1) if wall > 0 else None,
        "final_success": float(last["eval_success_rate"]),
        "resumes": resumes(log),
        "cpus": os.cpu_count(),
        "finished": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        **markers.score_or_none(run.run_dir),
    }
    markers.write(run.marker, marker)
    return marker


def resumes(log: str) -> int:
    """How often `launch` resumed the run: its command lines in train.log, not the lines where
    hindsight, stopped, suggests `hindsight train --resume ...` itself."""
    return sum(line.split()[1:5] == RESUME_WORDS for line in log.splitlines())


def slots(run: Run, jobs: int) -> int:
    """The job slots a run takes: one per core it keeps busy, at most all of them."""
    return min(run.cores, jobs)


def execute(
    runs: Sequence[Run],
    jobs: int,
    deadline: schedule.Deadline | None = None,
    span: bool = False,
) -> None:
    """Run what is not done, `jobs` at a time. SIGINT/SIGTERM stop the children (each keeps
    its checkpoint) and exit with a message, so the same command resumes later.
    A run that another figure has finished with the same arguments is shared, not trained.
    With a `deadline`, a run starts only if it is expected to finish before it; with `span`
    too, a run longer than the whole sitting (from now to the deadline) starts anyway and is
    stopped at the deadline (SIGTERM: every rank saves between two cycles) for the next
    sitting to resume. A run that keeps N cores busy (ranks x threads, `cores`) takes min(N,
    jobs) of the slots, and waits, with the runs queued behind it, until they are free: runs
    start in the order given. A run put off for want of time is looked at again whenever
    a run finishes, since that run's speed may be faster than the one it was planned at."""
    opened = time.time()
    shared = len(markers.share_finished(runs))
    states = {run: state(run) for run in runs}
    counts = {s: sum(v == s for v in states.values()) for s in ("done", "partial", "new")}
    print(
        f"{len(runs)} runs: {counts['done']} done (skipped; {shared} shared just now), "
        f"{counts['partial']} to resume, "
        f"{counts['new']} to start; {jobs} at a time",
        flush=True,
    )
    sitting = _Sitting(jobs, deadline, span, opened, states)
    previous = {s: signal.signal(s, _raise_interrupt) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        while sitting.todo or sitting.running:
            sitting.fill()
            time.sleep(0.5)
            sitting.pause_due()
            sitting.reap()
    except KeyboardInterrupt:
        stopped = sitting.stop_all()
        raise SystemExit(f"interrupted: {stopped} run(s) stopped; rerun to resume") from None
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    if sitting.later:
        print(
            f"{len(sitting.later)} run(s) not started: they would not finish before --until",
            flush=True,
        )
    if sitting.failed:
        raise SystemExit(f"{len(sitting.failed)} run(s) failed; their train.log says why")


class _Sitting:
    """One call of `execute`: the queue in the order given, the children running, and what
    became of each run (failed, left for a later sitting, to be paused at the deadline)."""

    def __init__(
        self,
        jobs: int,
        deadline: schedule.Deadline | None,
        span: bool,
        opened: float,
        states: dict[Run, State],
    ) -> None:
        self.jobs, self.deadline, self.span, self.opened = jobs, deadline, span, opened
        self.states = states
        self.todo = [r for r in states if states[r] != "done"]
        self.running: dict[Run, subprocess.Popen[bytes]] = {}
        self.failed: list[Run] = []
        self.later: list[Run] = []  # put off: looked at again when a run finishes
        self.told: set[Run] = set()  # put off and said so (once per sitting)
        self.looked: set[Run] = set()  # heads already looked for elsewhere (not again)
        self.pause_at: dict[Run, float] = {}  # spanning runs: when to stop them
        self.pausing: set[Run] = set()

    def fill(self) -> None:
        """Start runs from the head of the queue while their slots are free. The deadline is
        asked before the slots, so no slot idles waiting for a run that cannot fit."""
        while self.todo:
            run = self.todo[0]
            if not self._admit(run):
                self.todo.pop(0)
                continue
            if sum(slots(r, self.jobs) for r in self.running) + slots(run, self.jobs) > self.jobs:
                return
            print(f"{self.states[self.todo.pop(0)]:7s} {run.run_dir}", flush=True)
            self.running[run] = launch(run)

    def _admit(self, run: Run) -> bool:
        """False when the head leaves the queue: another figure finished it meanwhile (it is
        shared), or it would not finish before the deadline (a later sitting's)."""
        if self.states[run] == "new" and run not in self.looked and markers.share_finished([run]):
            return False
        self.looked.add(run)
        if self.deadline is None:
            return True
        done = schedule.steps_done(run.run_dir) if self.states[run] == "partial" else 0
        verdict, why = self.deadline.decide(run, run.total_steps - done, self.opened, self.span)
        if verdict == "later":
            self.later.append(run)
            if run not in self.told:
                print(f"later   {run.run_dir}: {why}", flush=True)
                self.told.add(run)
            return False
        if verdict == "span" and run not in self.pause_at:
            print(f"span    {run.run_dir}: {why}", flush=True)
            self.pause_at[run] = self.deadline.at
        return True

    def pause_due(self) -> None:
        """SIGTERM the spanning runs whose deadline has come (each saves its checkpoint)."""
        for run in [r for r in self.running if r in self.pause_at and r not in self.pausing]:
            if time.time() >= self.pause_at[run]:
                print(f"stop    {run.run_dir}: --until reached", flush=True)
                self.running[run].send_signal(signal.SIGTERM)
                self.pausing.add(run)

    def reap(self) -> None:
        """Collect the children that have exited: mark and report each, note the failures."""
        for run, proc in [(r, p) for r, p in self.running.items() if p.poll() is not None]:
            del self.running[run]
            if not _ended(run, proc.returncode, run in self.pausing):
                self.failed.append(run)
            elif self.deadline is not None and run.marker.exists():
                self.deadline = self.deadline.refreshed()  # plan the rest at its speed,
                self.todo[:0] = self.later  # which may fit what was put off, in its order
                self.later = []

    def stop_all(self) -> int:
        """Terminate the children and wait for each to save; returns how many there were."""
        for proc in self.running.values():
            proc.terminate()
        for proc in self.running.values():
            proc.wait()
        return len(self.running)


def _ended(run: Run, returncode: int | None, stopped: bool) -> bool:
    """Say how a child ended (done with its marker written, paused at --until, or failed);
    False if it failed."""
    if stopped and returncode == 128 + signal.SIGTERM and state(run) == "partial":
        steps = schedule.steps_done(run.run_dir)
        print(
            f"paused  {run.run_dir}: checkpoint saved, {steps:,} of {run.total_steps:,} env "
            "steps at its last epoch; rerun to resume",
            flush=True,
        )
        return True
    if returncode != 0:
        print(f"FAILED  {run.run_dir} (exit {returncode}; see train.log)", flush=True)
        return False
    m = finish(run)
    final = f", {m[markers.SCORE]:.2f} on 100 episodes" if markers.SCORE in m else ""
    print(
        f"done    {run.env} {run.variant} s{run.seed}: success "
        f"{m['final_success']:.2f}{final} at {m['env_steps']} steps, "
        f"{m['wall_seconds']} s, {m['env_steps_per_s']} env steps/s",
        flush=True,
    )
    return True


def _raise_interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt

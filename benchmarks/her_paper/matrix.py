"""The paper figures' whole matrix as one queue, for sittings of known length: every
figure's runs in an order that fills the acceptance rows first, `--jobs` at a time, each
started only when it is expected to finish before `--until`; then every figure's summary
and PNGs.

    python -m benchmarks.her_paper.matrix --list                 # done, left, hours left
    python -m benchmarks.her_paper.matrix --jobs 2 --until 12:20  # one sitting
    python -m benchmarks.her_paper.matrix --jobs 2 --until +3h --rate 120

The order: Fig 3 on FetchPush, Fig 4, Fig 5, Fig 6, the extensions, Fig 3 on FetchPickAndPlace,
the 8-worker FetchSlide run; within a figure seed 1 of every variant before seed 2, so a sitting
cut short leaves every row with a seed rather than some rows with three. Partial runs (a
checkpoint left by `--span` or a stop) go before all of them, in that order. A run whose
arguments an earlier run of the queue has (Fig 5's `her-sparse` is Fig 3's `her-future-k4`) is
not queued again: the report copies it (`markers.share_finished`). The 8-worker run's one
process on 2 threads takes every job slot (runner.cores), so it runs alone. Speeds come from the
finished runs of each kind, as for one figure's `--until` (schedule.py); `--rate` is used only
for the kinds none of whose runs has finished, and without it those runs wait for a sitting that
has one. They are read again whenever a run finishes, so a kind's first run to finish in a
sitting replaces `--rate` for the rest of it.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from pathlib import Path

from benchmarks.her_paper import (
    experiment,
    extensions_push,
    multi_goal,
    runner,
    schedule,
    shaped_reward,
    single_goal,
    slide_8workers,
    strategies,
)

QUEUE: tuple[tuple[experiment.Figure, tuple[str, ...] | None], ...] = (
    (multi_goal.FIGURE, ("FetchPush-v4",)),
    (single_goal.FIGURE, None),
    (shaped_reward.FIGURE, None),
    (strategies.FIGURE, None),
    (extensions_push.FIGURE, None),
    (multi_goal.FIGURE, ("FetchPickAndPlace-v4",)),
    (slide_8workers.FIGURE, None),
)
"""(figure, its tasks in this place of the queue; None: all of them), in the order run."""


def _reporter(figure: experiment.Figure) -> Callable[[list[str]], object]:
    if figure is slide_8workers.FIGURE:
        return slide_8workers.main
    return lambda argv: experiment.main(figure, argv)


def queue(out: Path, runs: Path) -> list[tuple[experiment.Figure, runner.Run]]:
    """Every run of the matrix with its figure, in the order they are run (module docstring),
    each set of complete arguments once."""
    seen: set[tuple[str, ...]] = set()
    order: list[tuple[experiment.Figure, runner.Run]] = []
    for figure, envs in QUEUE:
        argv = ["--out", str(out), "--runs", str(runs), *(["--envs", *envs] if envs else [])]
        planned = experiment.plan(figure, experiment.parser(figure).parse_args(argv))
        for run in sorted(planned, key=lambda r: r.seed):  # stable: variants keep their order
            if run.args not in seen:
                seen.add(run.args)
                order.append((figure, run))
    # A partial run (one that spanned sittings, or was stopped) goes first: its checkpoint
    # lives only on this machine, and finishing it frees the slots it would hold later.
    return sorted(order, key=lambda item: runner.state(item[1]) != "partial")


def listing(todo: Sequence[tuple[experiment.Figure, runner.Run]], out: Path) -> list[str]:
    """Per place in the queue: runs done and left, env steps left, and the run-hours left
    (each run's expected duration at its kind's finished speed, or at its own speed so far
    when it is partial and none of its kind has finished, as the queue plans it; "?" where
    neither is known)."""
    known = schedule.speeds(out)
    rows = ["| figure | task | done | left | env steps left | run-hours left |", "|---" * 6 + "|"]
    total, unknown = 0.0, False
    for figure, envs in QUEUE:
        mine = [r for f, r in todo if f is figure and (envs is None or r.env in envs)]
        left = [r for r in mine if runner.state(r) != "done"]
        steps = [r.total_steps - schedule.steps_done(r.run_dir) for r in left]
        needs = [schedule.needed_seconds(r, n, known) for r, n in zip(left, steps, strict=True)]
        hours = [s for s in needs if s is not None]
        shown = f"{sum(hours) / 3600:.1f}"
        if len(hours) < len(left):  # some runs' speed unknown: what is known, then "?"
            shown, unknown = f"{shown} + ?" if hours else "?", True
        total += sum(hours) / 3600
        rows.append(
            f"| {figure.name} | {', '.join(envs or tuple(figure.budgets))} | "
            f"{len(mine) - len(left)} | {len(left)} | {sum(steps) / 1e6:.2f}M | {shown} |"
        )
    more = ", plus the ? rows (no speed measured for some of their runs yet)" if unknown else ""
    rows.append(
        f"\n{total:.1f} run-hours left{more}; one-process runs side by side share them out "
        "(--jobs), the 8-worker FetchSlide runs take every slot (both cores)."
    )
    return rows


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--jobs", type=int, default=1, help="runs at once (default 1)")
    p.add_argument(
        "--until",
        help="start a run only if it is expected to finish before this time: HH:MM, +90m, "
        "+2h or 2026-12-18T06:30 (without it the queue runs to its end)",
    )
    p.add_argument(
        "--rate",
        type=float,
        help="env steps/s for the kinds of run none of which has finished yet (with --until)",
    )
    p.add_argument(
        "--span",
        action="store_true",
        help="with --until: a run longer than the whole sitting (an 8-worker FetchSlide run) "
        "starts anyway, is stopped at TIME with its checkpoint, and the next sitting resumes it",
    )
    p.add_argument("--list", action="store_true", help="print what is done and left; no runs")
    p.add_argument("--no-report", action="store_true", help="skip the summaries at the end")
    p.add_argument("--out", type=Path, default=runner.RESULTS, help="results folder")
    p.add_argument("--runs", type=Path, default=runner.RUNS, help="run directories")
    p.add_argument("--reps", type=int, default=2000, help="bootstrap resamples")
    return p


def main(argv: Sequence[str] | None = None) -> None:
    args = parser().parse_args(argv)
    if args.jobs < 1:
        raise SystemExit(f"--jobs must be >= 1, got {args.jobs}")
    if (args.rate is not None or args.span) and args.until is None:
        raise SystemExit("--rate and --span plan a sitting that --until ends; give --until too")
    if args.rate is not None and args.rate <= 0:
        raise SystemExit(f"--rate must be > 0 env steps/s, got {args.rate}")
    todo = queue(args.out, args.runs)
    if args.list:
        print("\n".join(listing(todo, args.out)))
        return
    runs = [r for _, r in todo]
    deadline = None
    if args.until is not None:
        at = schedule.parse_until(args.until)
        deadline = schedule.Deadline.filling(at, args.out, args.rate, runs)
    runner.execute(runs, args.jobs, deadline, args.span)
    if args.no_report:
        return
    common = ["--out", str(args.out), "--runs", str(args.runs), "--reps", str(args.reps)]
    figures = {f.name: f for f, _ in QUEUE}
    for figure in figures.values():
        if any(r.marker.exists() for f, r in todo if f is figure):
            _reporter(figure)([*common, "--report-only"])


if __name__ == "__main__":
    main()

"""One figure's command line: plan its runs, run what is not done, then write its statistics
and plots. Every figure module defines a `Figure` and calls `main(FIGURE)`."""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from benchmarks.her_paper import markers, report, runner, schedule


@dataclass(frozen=True)
class Figure:
    name: str
    title: str
    budgets: dict[str, int]
    """Env steps per run for each task: the planned budget, 2x the steps the recipe needs for
    0.9 (the default of --budget)."""
    variants: tuple[runner.Variant, ...]
    findings: tuple[report.Finding, ...]
    seeds: int = 3
    extra: tuple[str, ...] = ()
    """`hindsight train` arguments every run of the figure gets (e.g. --single-goal)."""
    preset: str | None = None
    """The recipe when --preset is not given (None: each task's own, runner.PRESETS)."""
    matrix: tuple[str, ...] | None = None
    """The variants run when --variants is not given: the reduced matrix (None: all)."""

    @property
    def planned(self) -> tuple[runner.Variant, ...]:
        """The variants of the matrix, in the figure's order."""
        return tuple(v for v in self.variants if self.matrix is None or v.name in self.matrix)


def parser(figure: Figure) -> argparse.ArgumentParser:
    budgets = ", ".join(f"{e} {s:,}" for e, s in figure.budgets.items())
    p = argparse.ArgumentParser(
        description=f"{figure.title}: {len(figure.planned)} variants x {len(figure.budgets)} "
        f"task(s) x {figure.seeds} seeds; env steps per run: {budgets}. Rerun the same command "
        "to resume: finished runs are skipped, partial ones resumed from their checkpoint."
    )
    p.add_argument("--envs", nargs="+", help=f"tasks (default {' '.join(figure.budgets)})")
    p.add_argument("--seeds", type=int, default=figure.seeds, help="runs per variant")
    p.add_argument("--budget", type=int, help="env steps per run (default: the figure's plan)")
    p.add_argument(
        "--preset",
        help="recipe for every task, e.g. fetch-push-fa (default: each task's own preset, "
        f"{' '.join(f'{e}={n}' for e, n in runner.PRESETS.items())})",
    )
    p.add_argument("--cycles", type=int, help="cycles per epoch, i.e. between evaluations")
    p.add_argument("--jobs", type=int, default=1, help="runs at once (default 1)")
    p.add_argument(
        "--variants",
        nargs="+",
        help=f"run only these variants (default: {' '.join(v.name for v in figure.planned)})",
    )
    p.add_argument(
        "--until",
        help="start a run only if it is expected to finish before this time: HH:MM (local), "
        "+90m, +2h or 2026-12-18T06:30; speed from the task's finished runs, or --rate",
    )
    p.add_argument(
        "--rate", type=float, help="env steps/s a run is expected to make (with --until)"
    )
    p.add_argument(
        "--span",
        action="store_true",
        help="with --until: a run longer than the whole sitting starts anyway, is stopped at TIME "
        "with its checkpoint, and the next sitting resumes it (the 8-worker FetchSlide runs)",
    )
    p.add_argument("--set", action="append", default=[], help="KEY=VALUE for every run")
    p.add_argument("--out", type=Path, default=runner.RESULTS, help="results folder")
    p.add_argument("--runs", type=Path, default=runner.RUNS, help="run directories")
    p.add_argument("--tag", default="", help="suffix of the figure's folder, e.g. _tiny")
    p.add_argument("--reps", type=int, default=2000, help="bootstrap resamples")
    p.add_argument(
        "--report-only",
        action="store_true",
        help="no training: share runs other figures finished, score final policies on 100 "
        "episodes where a marker lacks it, then statistics and plots",
    )
    return p


def plan(figure: Figure, args: argparse.Namespace) -> list[runner.Run]:
    """The runs the flags ask for; unknown tasks or variants are refused in one line."""
    envs = args.envs or list(figure.budgets)
    if args.seeds < 1 or (args.budget is not None and args.budget < 1):
        raise SystemExit("--seeds and --budget must be >= 1; e.g. --seeds 3 --budget 4000")
    unknown = set(args.variants or []) - {v.name for v in figure.variants}
    if unknown:
        known = " ".join(v.name for v in figure.variants)
        raise SystemExit(f"unknown variant(s) {' '.join(sorted(unknown))}; choose from {known}")
    chosen = args.variants or [v.name for v in figure.planned]
    variants = [v for v in figure.variants if v.name in chosen]
    if not args.budget and any(e not in figure.budgets for e in envs):
        raise SystemExit(f"no default budget for {envs}; give --budget STEPS")
    budgets = {e: args.budget or figure.budgets[e] for e in envs}
    extra: list[str] = list(figure.extra)
    if args.cycles:
        extra += ["--set", f"cycles_per_epoch={args.cycles}"]
    for item in args.set:
        extra += ["--set", item]
    name = figure.name + args.tag
    preset = args.preset or figure.preset
    return runner.plan(name, budgets, variants, args.seeds, preset, extra, args.out, args.runs)


def scope(figure: Figure, args: argparse.Namespace) -> list[runner.Run]:
    """The runs a summary covers: every task and matrix variant of the figure (with the flags'
    seeds and budget) and whatever else the flags name. A command that trains a few variants
    (two lanes share a figure) thus never replaces the figure's summary with one of those few."""
    asked = set(args.variants or ())
    names = [v.name for v in figure.variants if v in figure.planned or v.name in asked]
    envs = list(dict.fromkeys([*figure.budgets, *(args.envs or ())]))
    return plan(figure, argparse.Namespace(**{**vars(args), "variants": names, "envs": envs}))


def deadline(args: argparse.Namespace, runs: Sequence[runner.Run]) -> schedule.Deadline | None:
    """--until as a deadline with each task's expected speed (refused without one)."""
    if args.until is None:
        if args.rate is not None or args.span:
            raise SystemExit("--rate and --span plan a sitting that --until ends; give --until too")
        return None
    if args.rate is not None and args.rate <= 0:
        raise SystemExit(f"--rate must be > 0 env steps/s, got {args.rate}")
    at = schedule.parse_until(args.until)
    return schedule.Deadline.of(at, args.out, args.rate, runs)


def finalize(runs: Sequence[runner.Run]) -> None:
    """Before the statistics (with --report-only too): share runs that other figures have
    finished since, and score on 100 episodes the finished runs whose marker lacks it."""
    markers.share_finished(runs)
    markers.backfill(runs)


def main(figure: Figure, argv: Sequence[str] | None = None) -> dict[str, object]:
    args = parser(figure).parse_args(argv)
    runs = plan(figure, args)
    name = figure.name + args.tag
    start = time.perf_counter()
    if not args.report_only:
        print(f"{name}: {' '.join(runs[0].args)} ... (first run's arguments)", flush=True)
        runner.execute(runs, args.jobs, deadline(args, runs), args.span)
    runs = scope(figure, args)
    finalize(runs)
    data = report.summary(name, figure.title, runs, figure.findings, figure.budgets, args.reps)
    paths = report.write(name, data, runs, args.out, args.reps)
    report.print_summary(data)
    print(f"{name}: wrote {' '.join(p.name for p in paths)} in {time.perf_counter() - start:.0f} s")
    return data

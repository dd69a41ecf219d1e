"""Shared machinery of the HER-paper experiments: a budget, a pool of `hindsight train`
processes (one per run, at most `--jobs` at once), one CSV per run, and mean +- std curves.

Every run is a separate `python -m hindsight train` process, so runs share nothing and a crash
loses one run. Layout under `--out` (default benchmarks/results/her_paper/):

    <experiment>/<env>__<variant>__s<seed>.csv   one per run (env steps, success, wall time)
    <experiment>.png                             the summary figure
    <experiment>_summary.csv                     final / best / average success per variant
    runs/<experiment>/...                        full run directories (git-ignored)
"""

from __future__ import annotations

import argparse
import csv
import subprocess
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from benchmarks.common import start_train

RESULTS = Path(__file__).resolve().parents[1] / "results" / "her_paper"
PAPER_TASKS = ("FetchPush-v4", "FetchSlide-v4", "FetchPickAndPlace-v4")
PAPER_EPOCH_STEPS = 40_000
"""One paper epoch: 8 workers x 2 episodes x 50 cycles = 800 episodes of 50 steps."""
# One process standing in for the paper's 8 workers: 16 envs x 50 steps per cycle and a batch
# of 1024 (= 8 x 128) make one of our epochs of 50 cycles exactly a paper epoch. Networks are
# the paper's 3 x 64 (baselines uses 256); on 2 CPU cores they cost a quarter of the time.
RECIPE = (
    "--num-envs", "16", "--batch-size", "1024",
    "--set", "ddpg.hidden_sizes=[64,64,64]", "--set", "torch_threads=1",
)  # fmt: skip
CSV_COLUMNS = ("env_steps", "epoch", "wall_seconds", "eval_success_rate", "train_success_rate")


@dataclass(frozen=True)
class Variant:
    """One curve of a figure: a label and the `hindsight train` arguments that make it."""

    name: str
    args: tuple[str, ...]


@dataclass(frozen=True)
class Run:
    env: str
    variant: Variant
    seed: int
    csv: Path
    run_dir: Path


def parser(doc: str, full_budget: str) -> argparse.ArgumentParser:
    """The flags every experiment shares; `full_budget` goes into --help."""
    p = argparse.ArgumentParser(
        description=doc, epilog=full_budget, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--quick", action="store_true", help="smoke check in minutes (FetchReach-v4)")
    p.add_argument("--envs", nargs="+", help=f"tasks (default: {' '.join(PAPER_TASKS)})")
    p.add_argument("--seeds", type=int, help="seeds per variant (default 5, as the paper)")
    p.add_argument("--steps", type=int, help="env steps per run (default 8,000,000)")
    p.add_argument("--minutes", type=float, help="wall-time limit per run (default none)")
    p.add_argument("--cycles", type=int, help="cycles per epoch, i.e. per evaluation (50)")
    p.add_argument("--jobs", type=int, default=2, help="runs at once (this machine: at most 2)")
    p.add_argument("--out", type=Path, default=RESULTS, help="results folder")
    p.add_argument("--skip-existing", action="store_true", help="reuse runs whose CSV exists")
    p.add_argument("--variants", nargs="+", help="run only these variants (names as plotted)")
    p.add_argument(
        "--set", action="append", default=[], help="KEY=VALUE passed to every hindsight train"
    )
    return p


def train_args(args: argparse.Namespace) -> tuple[list[str], list[str]]:
    """(tasks, arguments common to every run) from the shared flags and --quick defaults."""
    quick = args.quick
    envs = args.envs or (["FetchReach-v4"] if quick else list(PAPER_TASKS))
    steps = args.steps or (1500 if quick else 200 * PAPER_EPOCH_STEPS)
    cycles = args.cycles or (2 if quick else 50)
    common = ["--total-steps", str(steps), "--set", f"cycles_per_epoch={cycles}"]
    # Quick runs use baselines' 2 envs and batch 256: FetchReach learns in ~1000 steps.
    common += ["--set", "torch_threads=1"] if quick else list(RECIPE)
    if args.minutes:
        common += ["--set", f"time_limit_s={args.minutes * 60:g}"]
    for item in args.set:
        common += ["--set", item]
    return envs, common


def plan(
    experiment: str, envs: Sequence[str], variants: Sequence[Variant], seeds: int, out: Path
) -> list[Run]:
    runs = []
    for env in envs:
        for variant in variants:
            for seed in range(1, seeds + 1):
                stem = f"{env}__{variant.name}__s{seed}"
                runs.append(
                    Run(
                        env,
                        variant,
                        seed,
                        out / experiment / f"{stem}.csv",
                        out / "runs" / experiment / stem,
                    )
                )
    return runs


def execute(runs: Sequence[Run], common: Sequence[str], jobs: int, skip_existing: bool) -> None:
    """Run every `hindsight train` process, at most `jobs` at a time; one CSV per run."""
    todo = [r for r in runs if not (skip_existing and r.csv.exists())]
    running: list[tuple[Run, subprocess.Popen[bytes], float]] = []
    done, failed = len(runs) - len(todo), []
    start = time.perf_counter()
    while todo or running:
        while todo and len(running) < jobs:
            run = todo.pop(0)
            running.append((run, _launch(run, common), time.perf_counter()))
        time.sleep(0.5)
        for item in [r for r in running if r[1].poll() is not None]:
            running.remove(item)
            run, proc, t0 = item
            done += 1
            if proc.returncode != 0:
                failed.append(run)
                print(f"[{done}/{len(runs)}] FAILED {run.run_dir} (see train.log)", flush=True)
                continue
            rows = _copy_csv(run)
            last = rows[-1] if rows else {"eval_success_rate": "nan", "env_steps": "0"}
            print(
                f"[{done}/{len(runs)}] {run.env} {run.variant.name} s{run.seed}: success "
                f"{float(last['eval_success_rate']):.2f} at {int(float(last['env_steps']))} "
                f"steps, {time.perf_counter() - t0:.0f} s (total {time.perf_counter() - start:.0f}"
                " s)",
                flush=True,
            )
    if failed:
        raise SystemExit(f"{len(failed)} run(s) failed; their train.log says why")


def _launch(run: Run, common: Sequence[str]) -> subprocess.Popen[bytes]:
    args = ["--env", run.env, "--seed", str(run.seed), *common, *run.variant.args]
    return start_train(run.run_dir, args)


def _copy_csv(run: Run) -> list[dict[str, str]]:
    with open(run.run_dir / "progress.csv", newline="") as f:
        rows = [{k: r[k] for k in CSV_COLUMNS} for r in csv.DictReader(f)]
    run.csv.parent.mkdir(parents=True, exist_ok=True)
    with open(run.csv, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=CSV_COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    return rows


def curves(runs: Sequence[Run]) -> tuple[np.ndarray, np.ndarray]:
    """(env steps [E], success [seeds, E]) of runs of one variant, cut to the shortest run
    (time-limited runs of different seeds may stop after different numbers of epochs)."""
    data = []
    for run in runs:
        with open(run.csv, newline="") as f:
            rows = list(csv.DictReader(f))
        data.append(
            (
                np.array([float(r["env_steps"]) for r in rows]),
                np.array([float(r["eval_success_rate"]) for r in rows]),
            )
        )
    n = min(len(s) for _, s in data)
    return data[0][0][:n], np.stack([s[:n] for _, s in data])


def groups(runs: Sequence[Run]) -> dict[tuple[str, str], list[Run]]:
    """Runs by (env, variant name), in plan order."""
    out: dict[tuple[str, str], list[Run]] = {}
    for run in runs:
        out.setdefault((run.env, run.variant.name), []).append(run)
    return out


def summarise(experiment: str, runs: Sequence[Run], out: Path) -> list[dict[str, object]]:
    """Per (env, variant): final, best and average success, mean and std over seeds."""
    rows: list[dict[str, object]] = []
    for (env, name), members in groups(runs).items():
        steps, success = curves(members)
        rows.append(
            {
                "env": env,
                "variant": name,
                "seeds": len(members),
                "env_steps": int(steps[-1]),
                "final_mean": round(float(success[:, -1].mean()), 3),
                "final_std": round(float(success[:, -1].std()), 3),
                "best_mean": round(float(success.max(1).mean()), 3),
                "average_mean": round(float(success.mean(1).mean()), 3),
                "average_std": round(float(success.mean(1).std()), 3),
            }
        )
    path = out / f"{experiment}_summary.csv"
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    for row in rows:
        print(
            f"{row['env']:22s} {row['variant']:24s} final {row['final_mean']:.2f} +- "
            f"{row['final_std']:.2f}  best {row['best_mean']:.2f}  average "
            f"{row['average_mean']:.2f}  ({row['seeds']} seeds, {row['env_steps']} steps)"
        )
    return rows


def plot_curves(experiment: str, runs: Sequence[Run], out: Path, title: str) -> Path:
    """One panel per task, one mean +- std band per variant, like the paper's figures."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    by = groups(runs)
    envs = list(dict.fromkeys(run.env for run in runs))
    fig, axes = plt.subplots(1, len(envs), figsize=(5 * len(envs), 3.8), squeeze=False)
    for ax, env in zip(axes[0], envs, strict=True):
        for (e, name), members in by.items():
            if e != env:
                continue
            steps, success = curves(members)
            mean, std = success.mean(0), success.std(0)
            style = "--" if name.startswith("ddpg") else "-"  # no-HER curves dashed
            ax.plot(steps, mean, style, label=f"{name} ({len(members)} seeds)")
            ax.fill_between(steps, np.clip(mean - std, 0, 1), np.clip(mean + std, 0, 1), alpha=0.2)
        ax.set_title(env)
        ax.set_xlabel("env steps")
        ax.set_ylabel("eval success rate")
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    path = out / f"{experiment}.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def main(
    experiment: str,
    variants: Sequence[Variant],
    args: argparse.Namespace,
    title: str,
) -> tuple[list[Run], list[dict[str, object]]]:
    """Plan, run, summarise and plot the curves of one experiment (quick runs kept apart)."""
    name = f"{experiment}_quick" if args.quick else experiment
    if args.variants:
        unknown = set(args.variants) - {v.name for v in variants}
        if unknown:
            known = " ".join(v.name for v in variants)
            raise SystemExit(f"unknown variant(s) {' '.join(sorted(unknown))}; choose from {known}")
        variants = [v for v in variants if v.name in args.variants]
    envs, common = train_args(args)
    seeds = args.seeds or (2 if args.quick else 5)
    runs = plan(name, envs, variants, seeds, args.out)
    shape = f"{len(variants)} variants x {len(envs)} tasks x {seeds} seeds"
    print(f"{name}: {len(runs)} runs ({shape}), {args.jobs} at a time", flush=True)
    print(f"common args: {' '.join(common)}", flush=True)
    start = time.perf_counter()
    execute(runs, common, args.jobs, args.skip_existing)
    rows = summarise(name, runs, args.out)
    png = plot_curves(name, runs, args.out, title)
    print(f"{name}: wrote {png} and {name}_summary.csv in {time.perf_counter() - start:.0f} s")
    return runs, rows

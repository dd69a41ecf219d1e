"""Train a Fetch preset over several seeds, evaluate each final policy on 100 episodes, and
record steps and wall seconds to a success threshold.

    python -m benchmarks.fetch --preset fetch-push --seeds 0,1,2
    python -m benchmarks.fetch --preset fetch-reach --seeds 0 --threshold 0.95 --minutes 5

Writes benchmarks/results/fetch_<task>.json (one entry per seed under `seeds`, and medians),
fetch_<task>_s<seed>.csv per seed (env steps, wall seconds, periodic eval success) and
fetch_<task>.png (mean +- std over seeds against env steps and against wall seconds). The
headline is `final_success_100`: 100 deterministic episodes of the final policy. The periodic
eval (`eval_episodes`, 10 on the Fetch presets) only times the first crossing of the threshold;
steps to threshold do not depend on machine load, wall seconds do.
"""

from __future__ import annotations

import argparse
import csv
import json
import signal
import statistics
import subprocess
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from benchmarks.common import evaluate, start_train  # noqa: E402
from hindsight import presets  # noqa: E402
from hindsight.plots import read_progress  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
EPS = 1e-6
"""Rates are means of float32 flags: 0.9 may be stored as 0.89999998."""


def seed_figures(run: Path, threshold: float, final_success: float) -> dict[str, Any]:
    """One seed's entry from its progress.csv and its 100-episode final eval."""
    data = read_progress(run / "progress.csv")
    steps, wall = data["env_steps"], data["wall_seconds"]
    hit = next((i for i, s in enumerate(data["eval_success_rate"]) if s >= threshold - EPS), None)
    updates = data["updates"][-1]
    return {
        "steps_to_threshold": int(steps[hit]) if hit is not None else None,
        "seconds_to_threshold": wall[hit] if hit is not None else None,
        "final_success_100": final_success,
        "env_steps": int(steps[-1]),
        "wall_seconds": wall[-1],
        "env_steps_per_s": round(steps[-1] / wall[-1], 1),
        "ms_per_update": round(1000 * sum(data["time_update"]) / updates, 2) if updates else None,
    }


def median(values: list[Any]) -> float | None:
    """Median over seeds; a seed that never reached the threshold counts as infinitely late,
    so the median is None when half or more of the seeds missed it."""
    ranked = sorted(float("inf") if v is None else v for v in values)
    mid = statistics.median(ranked) if ranked else None
    return None if mid is None or mid == float("inf") else mid


def parse_stop_rule(text: str) -> tuple[int, float] | None:
    """`STEPS:SUCCESS` -> (steps, success); '' -> None."""
    if not text:
        return None
    try:
        steps, success = text.split(":")
        return int(float(steps)), float(success)
    except ValueError:
        raise SystemExit(
            f"--stop-below takes STEPS:SUCCESS, e.g. 200000:0.2; got {text!r}"
        ) from None


def hopeless(progress: Path, rule: tuple[int, float] | None) -> bool:
    """True once the run has passed rule's env steps with no periodic eval above its success:
    the screening rule fixed before the run starts, never a judgement made while watching."""
    if rule is None or not progress.exists():
        return False
    data = read_progress(progress)
    if not data or data["env_steps"][-1] < rule[0]:
        return False
    return max(data["eval_success_rate"]) <= rule[1] + EPS


def train_seed(run: Path, args: list[str], rule: tuple[int, float] | None) -> bool:
    """Train one seed into a fresh `run`; stop it (SIGINT, then wait) when `rule` says the
    run is hopeless. Returns whether it was stopped by the rule."""
    proc = start_train(run, args)
    stopped = False
    while proc.poll() is None:
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            if not stopped and hopeless(run / "progress.csv", rule):
                stopped = True
                print(f"{run.name}: stop rule {rule} met; stopping", flush=True)
                proc.send_signal(signal.SIGINT)
    if proc.returncode != 0 and not stopped:
        raise SystemExit(f"training failed (exit {proc.returncode}); see {run / 'train.log'}")
    return stopped


def plot_seeds(runs: list[Path], out: Path, title: str) -> None:
    curves = [read_progress(r / "progress.csv") for r in runs]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, x in zip(axes, ("env_steps", "wall_seconds"), strict=True):
        grid = np.unique(np.concatenate([c[x] for c in curves]))
        # A seed that ended early is held at its last value, so the band stays defined.
        ys = np.stack([np.interp(grid, c[x], c["eval_success_rate"]) for c in curves])
        mean, std = ys.mean(0), ys.std(0)
        ax.plot(grid, mean, label=f"mean of {len(curves)} seed(s)")
        ax.fill_between(grid, mean - std, mean + std, alpha=0.25, label="+- std")
        ax.set_xlabel(x.replace("_", " "))
        ax.set_ylabel("periodic eval success")
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="fetch-push")
    parser.add_argument("--seeds", default="0,1,2", help="comma-separated seeds")
    parser.add_argument("--minutes", type=float, default=60.0, help="wall budget per seed")
    parser.add_argument("--threshold", type=float, default=0.9)
    parser.add_argument("--episodes", type=int, default=100, help="final evaluation episodes")
    parser.add_argument("--set", action="append", default=[], help="passed to hindsight train")
    parser.add_argument("--runs", default=str(RESULTS / "runs"), help="run directories root")
    parser.add_argument(
        "--tag", default="", help="names a variant: runs PRESET-TAG_sN, writes fetch_TASK-TAG.*"
    )
    parser.add_argument(
        "--stop-below",
        default="",
        help="STEPS:SUCCESS: stop a seed whose periodic eval never exceeded SUCCESS by STEPS",
    )
    parser.add_argument(
        "--summarize-only", action="store_true", help="skip training and evaluation"
    )
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    rule = parse_stop_rule(args.stop_below)
    env_id = str(presets.load(args.preset).get("env_id", "FetchReach-v4"))
    task = env_id.split("-")[0].lower() + (f"-{args.tag}" if args.tag else "")
    name = args.preset + (f"-{args.tag}" if args.tag else "")
    RESULTS.mkdir(parents=True, exist_ok=True)

    entries, runs = [], []
    for seed in seeds:
        run = Path(args.runs) / f"{name}_s{seed}"
        runs.append(run)
        evaluation = run / "final_eval_100.json"
        if not args.summarize_only:
            train = ["--preset", args.preset, "--seed", str(seed), "--progress", "lines"]
            train += ["--set", f"time_limit_s={args.minutes * 60}"]
            for item in args.set:
                train += ["--set", item]
            stopped = train_seed(run, train, rule)  # output in RUN/train.log
            evaluation.write_text(
                json.dumps({**evaluate(run, args.episodes), "stopped_by_rule": stopped})
            )
        final_eval = json.loads(evaluation.read_text())
        final = final_eval["success_rate"]
        entry = {"seed": seed, **seed_figures(run, args.threshold, final)}
        entry["stopped_by_rule"] = bool(final_eval.get("stopped_by_rule", False))
        entries.append(entry)
        with open(RESULTS / f"fetch_{task}_s{seed}.csv", "w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(["env_steps", "wall_seconds", "eval_success_rate"])
            data = read_progress(run / "progress.csv")
            columns = (data["env_steps"], data["wall_seconds"], data["eval_success_rate"])
            for steps, wall, success in zip(*columns, strict=True):
                writer.writerow([int(steps), wall, success])

    figures = {
        "env": env_id,
        "preset": args.preset,
        "tag": args.tag,
        "overrides": args.set,
        "threshold": args.threshold,
        "stop_rule": args.stop_below or None,
        "final_eval_episodes": args.episodes,
        "seeds": entries,
        "median_steps_to_threshold": median([e["steps_to_threshold"] for e in entries]),
        "median_seconds_to_threshold": median([e["seconds_to_threshold"] for e in entries]),
        "median_final_success_100": statistics.median(e["final_success_100"] for e in entries),
    }
    (RESULTS / f"fetch_{task}.json").write_text(json.dumps(figures, indent=2) + "\n")
    plot_seeds(runs, RESULTS / f"fetch_{task}.png", f"{env_id} preset {args.preset}")
    print(json.dumps(figures))


if __name__ == "__main__":
    main()

"""Bit flipping (HER paper section 3.1): Figure 1 (success vs n, DQN against DQN+HER) and the
env steps / wall seconds DQN+HER needs to reach 0.9 eval success.

    python -m benchmarks.bitflip figure             # n = 5..50, 10,000 x n env steps per run
    python -m benchmarks.bitflip speed              # n = 15, 30, 50 with a 5-minute cap each

Both use the `bitflip` preset (16 envs, batch 256, 40 updates per cycle, future k = 4) and
differ only in `--strategy` (none = plain DQN). Every run is a `hindsight train` process; its
final policy is judged on 100 fresh episodes with `hindsight eval`. Writes, under
benchmarks/results/: bitflip.csv + bitflip.png + bitflip.json (figure), bitflip_speed.csv +
bitflip_speed.png + bitflip_speed.json (speed); full run directories go to results/runs/.
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from benchmarks.common import RESULTS, evaluate, run_train, write_result  # noqa: E402

LABELS = {"none": "DQN", "future": "DQN+HER (future, k=4)"}


def train_and_eval(
    out: Path, preset: str, args: list[str], eval_episodes: int = 100
) -> tuple[list[dict[str, str]], float]:
    """One `hindsight train` run into `out` (log in out/train.log), then the final policy's
    success on `eval_episodes` fresh episodes. Returns (progress rows, final success)."""
    run_train(out, ["--preset", preset, "--progress", "lines", *args])
    final = evaluate(out, eval_episodes)["success_rate"]
    with open(out / "progress.csv", newline="") as f:
        return list(csv.DictReader(f)), float(final)


def first_hit(rows: list[dict[str, str]], threshold: float) -> dict[str, str] | None:
    return next((r for r in rows if float(r["eval_success_rate"]) >= threshold), None)


def bitflip_args(n: int, strategy: str, steps: int, seed: int, extra: list[str]) -> list[str]:
    env_kwargs = json.dumps({"n_bits": n})
    return [
        *("--env-kwargs", env_kwargs, "--strategy", strategy),
        *("--total-steps", str(steps), "--seed", str(seed)),
        *extra,
    ]


def figure(opts: argparse.Namespace) -> None:
    """Paper Figure 1: final success rate vs n, same recipe and budget for both learners."""
    table: list[dict[str, Any]] = []
    for n in opts.ns:
        budget = opts.steps_per_bit * n
        for strategy in ("none", "future"):
            out = RESULTS / "runs" / f"bitflip_n{n}_{strategy}_s{opts.seed}"
            rows, final = train_and_eval(
                out, "bitflip", bitflip_args(n, strategy, budget, opts.seed, opts.set)
            )
            table.append(
                {
                    "n": n,
                    "budget_env_steps": budget,
                    "algo": LABELS[strategy],
                    "seed": opts.seed,
                    "final_success_100": final,
                    "best_eval_success": max(float(r["eval_success_rate"]) for r in rows),
                    "env_steps": int(rows[-1]["env_steps"]),
                    "wall_seconds": float(rows[-1]["wall_seconds"]),
                }
            )
            print(json.dumps(table[-1]), flush=True)
    write_csv(RESULTS / "bitflip.csv", table)
    plot_figure(table, opts.steps_per_bit, RESULTS / "bitflip.png")
    write_result("bitflip", {"steps_per_bit": opts.steps_per_bit, "runs": table})


def speed(opts: argparse.Namespace) -> None:
    """Env steps and wall seconds of DQN+HER to the first eval success >= threshold."""
    table: list[dict[str, Any]] = []
    curves: dict[int, list[dict[str, str]]] = {}
    for n, cap in zip(opts.ns, opts.caps, strict=True):
        out = RESULTS / "runs" / f"bitflip_speed_n{n}_s{opts.seed}"
        extra = ["--set", f"time_limit_s={opts.minutes * 60}", *opts.set]
        rows, final = train_and_eval(
            out, "bitflip", bitflip_args(n, "future", cap, opts.seed, extra)
        )
        hit = first_hit(rows, opts.threshold)
        curves[n] = rows
        table.append(
            {
                "n": n,
                "threshold": opts.threshold,
                "steps_to_threshold": int(hit["env_steps"]) if hit else None,
                "seconds_to_threshold": float(hit["wall_seconds"]) if hit else None,
                "updates_to_threshold": int(hit["updates"]) if hit else None,
                "final_success_100": final,
                "env_steps": int(rows[-1]["env_steps"]),
                "wall_seconds": float(rows[-1]["wall_seconds"]),
            }
        )
        print(json.dumps(table[-1]), flush=True)
    write_csv(RESULTS / "bitflip_speed.csv", table)
    plot_speed(curves, opts.threshold, RESULTS / "bitflip_speed.png")
    write_result("bitflip_speed", {"seed": opts.seed, "runs": table})


def write_csv(path: Path, table: list[dict[str, Any]]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(table[0]))
        writer.writeheader()
        writer.writerows(table)


def plot_figure(table: list[dict[str, Any]], steps_per_bit: int, path: Path) -> None:
    fig, ax = plt.subplots(figsize=(6, 4))
    for label in LABELS.values():
        points = [(r["n"], r["final_success_100"]) for r in table if r["algo"] == label]
        ax.plot(*zip(*points, strict=True), marker="o", label=label)
    ax.set_xlabel("number of bits n")
    ax.set_ylabel("success rate (100 eval episodes)")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(f"Bit flipping, random goals; budget {steps_per_bit:,} x n env steps")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot_speed(curves: dict[int, list[dict[str, str]]], threshold: float, path: Path) -> None:
    fig, ax = plt.subplots(figsize=(6, 4))
    for n, rows in curves.items():
        x = [float(r["wall_seconds"]) for r in rows]
        ax.plot(x, [float(r["eval_success_rate"]) for r in rows], label=f"n = {n}")
    ax.axhline(threshold, color="grey", ls="--", lw=1)
    ax.set_xlabel("wall seconds (one process, torch_threads = 1)")
    ax.set_ylabel("eval success rate (32 episodes)")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title("DQN+HER on bit flipping, random goals")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    fig = sub.add_parser("figure", help="paper Figure 1: success vs n, DQN and DQN+HER")
    fig.add_argument("--ns", type=int, nargs="+", default=[5, 10, 15, 20, 30, 40, 50])
    fig.add_argument("--steps-per-bit", type=int, default=10_000, help="budget = this x n")
    spd = sub.add_parser("speed", help="env steps and seconds of DQN+HER to the threshold")
    spd.add_argument("--ns", type=int, nargs="+", default=[15, 30, 50])
    spd.add_argument(
        "--caps", type=int, nargs="+", default=[100_000, 400_000, 1_500_000], help="env steps"
    )
    spd.add_argument("--minutes", type=float, default=5.0, help="wall-time cap per run")
    spd.add_argument("--threshold", type=float, default=0.9)
    for p in (fig, spd):
        p.add_argument("--seed", type=int, default=0)
        p.add_argument("--set", action="append", default=[], help="passed to hindsight train")
    opts = parser.parse_args()
    opts.set = [item for value in opts.set for item in ("--set", value)]
    if opts.command == "figure":
        figure(opts)
    else:
        speed(opts)


if __name__ == "__main__":
    main()

"""MountainCar with a sparse goal reward: DQN against DQN+HER (seed 000's comparison).

    python -m benchmarks.mountaincar                       # 3 seeds x 200k env steps each
    python -m benchmarks.mountaincar --seeds 0 --steps 100000

`MountainCarGoal-v0` is gymnasium's MountainCar-v0 through the goal adapter: achieved goal =
position, success = position >= 0.5, reward -1 until then, the episode ends on success. Both
learners use the `mountaincar` preset and differ only in `--strategy`. Writes
benchmarks/results/mountaincar.csv (every eval of every run), mountaincar.png (mean +- std
across seeds) and mountaincar.json (final success on 100 fresh episodes per run).
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from benchmarks.bitflip import LABELS, first_hit, train_and_eval, write_csv  # noqa: E402
from benchmarks.common import RESULTS, write_result  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--steps", type=int, default=200_000, help="env steps per run")
    parser.add_argument("--set", action="append", default=[], help="passed to hindsight train")
    opts = parser.parse_args()
    extra = [item for value in opts.set for item in ("--set", value)]

    curve_rows: list[dict[str, Any]] = []
    summary: list[dict[str, Any]] = []
    for strategy in ("none", "future"):
        for seed in opts.seeds:
            out = RESULTS / "runs" / f"mountaincar_{strategy}_s{seed}"
            args = ["--strategy", strategy, "--total-steps", str(opts.steps), "--seed", str(seed)]
            rows, final = train_and_eval(out, "mountaincar", args + extra)
            for r in rows:
                curve_rows.append(
                    {
                        "algo": LABELS[strategy],
                        "seed": seed,
                        "env_steps": int(r["env_steps"]),
                        "wall_seconds": float(r["wall_seconds"]),
                        "eval_success_rate": float(r["eval_success_rate"]),
                    }
                )
            hit = first_hit(rows, 0.9)
            summary.append(
                {
                    "algo": LABELS[strategy],
                    "seed": seed,
                    "final_success_100": final,
                    "best_eval_success": max(float(r["eval_success_rate"]) for r in rows),
                    "steps_to_0.9": int(hit["env_steps"]) if hit else None,
                    "env_steps": int(rows[-1]["env_steps"]),
                    "wall_seconds": float(rows[-1]["wall_seconds"]),
                }
            )
            print(json.dumps(summary[-1]), flush=True)
    write_csv(RESULTS / "mountaincar.csv", curve_rows)
    plot(curve_rows, opts.steps)
    write_result("mountaincar", {"steps_per_run": opts.steps, "runs": summary})


def plot(curve_rows: list[dict[str, Any]], steps: int) -> None:
    """Mean +- std over seeds on a common grid of env steps (evals fall on similar steps)."""
    grid = np.linspace(0, steps, 41)
    fig, ax = plt.subplots(figsize=(6, 4))
    for label in LABELS.values():
        runs = {r["seed"] for r in curve_rows if r["algo"] == label}
        curves = []
        for seed in sorted(runs):
            mine = [r for r in curve_rows if r["algo"] == label and r["seed"] == seed]
            x = [r["env_steps"] for r in mine]
            curves.append(np.interp(grid, x, [r["eval_success_rate"] for r in mine], left=0.0))
        mean, std = np.mean(curves, 0), np.std(curves, 0)
        ax.plot(grid, mean, label=f"{label} ({len(curves)} seeds)")
        ax.fill_between(grid, mean - std, mean + std, alpha=0.2)
    ax.set_xlabel("env steps")
    ax.set_ylabel("eval success rate (16 episodes)")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title("MountainCarGoal-v0: goal position 0.5, sparse reward")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(RESULTS / "mountaincar.png", dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    main()

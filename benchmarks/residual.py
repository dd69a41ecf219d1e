"""What `reward.residual` does on an env whose compute_reward leaves out a crash penalty.

Each (residual mode, seed) is one `hindsight train` run of `benchmarks.crash_env:CrashPointEnv`
with the defaults (one torch thread), then 100 fresh deterministic episodes of the final
policy: their success and their crash share (episodes that ended before the horizon; only a
crash ends one). The summary per mode (mean over seeds, and each seed) goes to
benchmarks/results/residual.json.

    python -m benchmarks.residual                           # none, real, all; seeds 0 1 2
    python -m benchmarks.residual --modes none all --seeds 0 --budget 4000
    python -m benchmarks.residual --no-train       # summarise runs trained side by side
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.common import machine, run_train, write_result

ENV = "benchmarks.crash_env:CrashPointEnv"


def one_run(
    out: Path, mode: str, seed: int, budget: int, kwargs: dict[str, Any], train: bool = True
) -> dict[str, Any]:
    """Train one run (unless `train` is False: runs trained before, side by side), then its
    final policy on 100 episodes: success and crash share."""
    from hindsight.policy import evaluate_run
    from hindsight.runio.rundir import progress_rows

    args = ["--env", ENV, "--seed", str(seed), "--total-steps", str(budget), "--progress", "none"]
    args += ["--torch-threads", "1", "--set", f"reward.residual={mode}"]
    if kwargs:
        args += ["--env-kwargs", json.dumps(kwargs)]
    if train:
        run_train(out, args)
    wall = float(progress_rows(out / "progress.csv")[-1]["wall_seconds"])
    stats = evaluate_run(out, episodes=100, seed=12345)
    horizon = 50
    return {
        "seed": seed,
        "success": round(stats.success_rate, 3),
        "crash_share": round(float(np.mean(stats.lengths < horizon)), 3),
        "mean_length": round(float(np.mean(stats.lengths)), 1),
        "wall_s": round(wall, 1),
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--modes", nargs="+", default=["none", "real", "all"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--budget", type=int, default=6000)
    parser.add_argument("--env-kwargs", type=json.loads, default={})
    parser.add_argument("--runs", type=Path, default=Path("runs/residual"))
    parser.add_argument("--tag", default="")
    parser.add_argument(
        "--no-train", action="store_true", help="summarise runs already in --runs (trained apart)"
    )
    argv = sys.argv[1:] if argv is None else argv
    args = parser.parse_args(argv)
    summary: dict[str, Any] = {
        "command": " ".join(["python -m benchmarks.residual", *argv]),
        "env": ENV,
        "env_kwargs": args.env_kwargs,
        "budget": args.budget,
        "eval": "100 deterministic episodes, seed 12345",
        "machine": machine(1),
        "modes": {},
    }
    for mode in args.modes:
        runs = [
            one_run(
                args.runs / f"{mode}_s{seed}",
                mode,
                seed,
                args.budget,
                args.env_kwargs,
                train=not args.no_train,
            )
            for seed in args.seeds
        ]
        summary["modes"][mode] = {
            "success": round(float(np.mean([r["success"] for r in runs])), 3),
            "crash_share": round(float(np.mean([r["crash_share"] for r in runs])), 3),
            "runs": runs,
        }
        print(mode, summary["modes"][mode], flush=True)
    write_result("residual" + (f"_{args.tag}" if args.tag else ""), summary)


if __name__ == "__main__":
    main()

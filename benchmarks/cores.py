"""One core against two for one recipe: the same seed and env steps, back to back, in four ways.

    python -m benchmarks.cores --preset fetch-push --steps 12000
    python -m benchmarks.cores --preset fetch-push --set ddpg.hidden_sizes=[128,128,128] --tag w128

The ways: one torch thread, collect then update (`sync`, the reference); two torch threads for
the learner; an actor process that collects the next cycle while the learner updates
(`collect_mode = process`) with one learner thread; and both. Each run starts from a fresh
directory and trains `--steps` env steps with evaluation once at the end, so the figure is
training throughput. Wall seconds need a quiet machine: run nothing else beside it. Writes
benchmarks/results/cores_<task>[-tag].json; the last printed line is the JSON object.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path
from typing import Any

from benchmarks.common import RESULTS, machine, run_train, write_result
from hindsight.config import presets
from hindsight.runio.plots import read_progress

WAYS: dict[str, list[str]] = {
    "sync_1thread": ["torch_threads=1", "collect_mode=sync"],
    "sync_2threads": ["torch_threads=2", "collect_mode=sync"],
    "process_1thread": ["torch_threads=1", "collect_mode=process"],
    "process_2threads": ["torch_threads=2", "collect_mode=process"],
}


def one_way(run: Path, preset: str, seed: int, steps: int, sets: list[str]) -> dict[str, Any]:
    """Train one way into a fresh `run`; its wall seconds, env steps/s and phase times."""
    args = ["--preset", preset, "--seed", str(seed), "--progress", "none"]
    # One epoch: a single evaluation at the end, so nearly all of the time is training
    # (horizon 50, the Fetch tasks').
    cycle = presets.load(preset)
    per_cycle = int(cycle.get("num_envs", 2)) * int(cycle.get("episodes_per_cycle", 1)) * 50
    for item in [*sets, f"total_steps={steps}", f"cycles_per_epoch={max(1, steps // per_cycle)}"]:
        args += ["--set", item]
    start = time.perf_counter()
    run_train(run, args)
    wall = time.perf_counter() - start
    data = read_progress(run / "progress.csv")
    done = int(data["env_steps"][-1])
    return {
        "wall_seconds": round(wall, 2),
        "train_wall_seconds": round(data["wall_seconds"][-1], 2),
        "env_steps": done,
        "env_steps_per_s": round(done / data["wall_seconds"][-1], 1),
        "time_collect": round(sum(data["time_collect"]), 2),
        "time_update": round(sum(data["time_update"]), 2),
        "eval_success_rate": data["eval_success_rate"][-1],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="fetch-push")
    parser.add_argument("--steps", type=int, default=12_000)
    parser.add_argument("--seed", type=int, default=5)
    parser.add_argument("--set", action="append", default=[], help="passed to hindsight train")
    parser.add_argument("--tag", default="")
    parser.add_argument("--runs", default=str(RESULTS / "runs" / "cores"))
    parser.add_argument("--ways", default=",".join(WAYS), help="comma-separated subset")
    args = parser.parse_args()
    env_id = str(presets.load(args.preset).get("env_id", "FetchReach-v4"))
    task = env_id.split("-")[0].lower() + (f"-{args.tag}" if args.tag else "")
    results: dict[str, Any] = {}
    for way in args.ways.split(","):
        run = Path(args.runs) / f"{task}_{way}"
        results[way] = one_way(run, args.preset, args.seed, args.steps, [*args.set, *WAYS[way]])
        print(way, results[way], flush=True)
    base = results.get("sync_1thread")
    if base:
        for figures in results.values():
            figures["speedup_vs_sync_1thread"] = round(
                base["train_wall_seconds"] / figures["train_wall_seconds"], 3
            )
    fastest = min(results, key=lambda w: results[w]["train_wall_seconds"])
    write_result(
        f"cores_{task}",
        {
            "env": env_id,
            "preset": args.preset,
            "overrides": args.set,
            "seed": args.seed,
            "steps": args.steps,
            "ways": results,
            "fastest": fastest,
            "load_average_before": os.getloadavg()[0],
            "machine": {**machine(1), "torch_threads": "per way"},
        },
    )


if __name__ == "__main__":
    main()

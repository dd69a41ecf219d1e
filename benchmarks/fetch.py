"""Train DDPG+HER on Fetch tasks with a preset and record the learning curve.

    python benchmarks/fetch.py                       # FetchPush-v4, preset fetch-push, 60 min
    python benchmarks/fetch.py --env FetchReach-v4 --preset fetch-reach --minutes 5

Writes benchmarks/results/fetch_<env>.csv (env steps, wall seconds, success) and a PNG,
prints the steps and wall seconds to the first eval success >= 0.9, env steps per second, and
milliseconds per update; the last line is one JSON object of these figures.
"""

from __future__ import annotations

import argparse
import csv
import json
import shutil
from pathlib import Path

from benchmarks.common import run_train

RESULTS = Path(__file__).resolve().parent / "results"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="FetchPush-v4")
    parser.add_argument("--preset", default="fetch-push")
    parser.add_argument("--minutes", type=float, default=60.0, help="wall-time budget")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threshold", type=float, default=0.9)
    parser.add_argument("--set", action="append", default=[], help="passed to hindsight train")
    parser.add_argument(
        "--summarize-only",
        action="store_true",
        help="skip training; summarise the existing run directory",
    )
    args = parser.parse_args()

    name = args.env.split("-")[0].lower()
    out = RESULTS / "runs" / f"fetch_{name}_s{args.seed}"
    cmd = [
        "--preset",
        args.preset,
        "--env",
        args.env,
        "--seed",
        str(args.seed),
        "--set",
        f"time_limit_s={args.minutes * 60}",
    ]
    for item in args.set:
        cmd += ["--set", item]
    if not args.summarize_only:
        run_train(out, cmd)

    with open(out / "progress.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    RESULTS.mkdir(exist_ok=True)
    curve = RESULTS / f"fetch_{name}.csv"
    with open(curve, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["env_steps", "wall_seconds", "eval_success_rate"])
        for r in rows:
            writer.writerow([r["env_steps"], r["wall_seconds"], r["eval_success_rate"]])
    shutil.copy(out / "learning_curve.png", RESULTS / f"fetch_{name}.png")

    # Rates are means of float32 flags: 0.9 may be stored as 0.89999998.
    hit = next((r for r in rows if float(r["eval_success_rate"]) >= args.threshold - 1e-6), None)
    last = rows[-1]
    collect = sum(float(r["time_collect"]) for r in rows)
    update = sum(float(r["time_update"]) for r in rows)
    figures = {
        "env": args.env,
        "preset": args.preset,
        "steps_to_threshold": int(hit["env_steps"]) if hit else None,
        "seconds_to_threshold": float(hit["wall_seconds"]) if hit else None,
        "best_success": max(float(r["eval_success_rate"]) for r in rows),
        "final_success": float(last["eval_success_rate"]),
        "env_steps": int(last["env_steps"]),
        "wall_seconds": float(last["wall_seconds"]),
        "env_steps_per_s_collect": int(last["env_steps"]) / collect,
        "env_steps_per_s_overall": int(last["env_steps"]) / float(last["wall_seconds"]),
        "ms_per_update": 1000 * update / int(last["updates"]),
    }
    print(
        f"threshold {args.threshold}: steps {figures['steps_to_threshold']}, "
        f"seconds {figures['seconds_to_threshold']}; best {figures['best_success']:.2f}"
    )
    (RESULTS / f"fetch_{name}.json").write_text(json.dumps(figures, indent=2))
    print(json.dumps(figures))


if __name__ == "__main__":
    main()

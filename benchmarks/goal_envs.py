"""Goal envs nobody here tuned for, trained with the defaults only (issue 21).

Each env of the suite is one `hindsight train` run with no preset and no learning flag: only
the env, its budget, the seed and `--horizon` where the env has no time limit of its own.
Afterwards `hindsight eval` runs 100 deterministic episodes. Per env the summary gives the
env steps (and wall seconds) of the first evaluation at >= 0.9 (10 episodes each, about
every 2,000 env steps), the step from which every evaluation stays >= 0.9, the final
100-episode success, and whether each target of the issue was met; progress.csv of each run
is copied to benchmarks/results/goal_envs/NAME.csv, the summary to
benchmarks/results/goal_envs.json.

    python -m benchmarks.goal_envs                  # the whole suite, one run at a time
    python -m benchmarks.goal_envs --only point-01  # some of it; others keep their entries
    python -m benchmarks.goal_envs --only point-01 --budget 10000 --tag ratio1 \
        --set updates_per_step=1                    # an alternative default, for comparison

Needs the bench extra (stable-baselines3, panda-gym); an env whose package is missing is
reported as skipped. Wall seconds depend on the machine and its load.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import importlib.util
import json
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from benchmarks.common import RESULTS, run_train

SB3_BITS = "stable_baselines3.common.envs.bit_flipping_env:BitFlippingEnv"


@dataclass(frozen=True)
class Case:
    env: str
    budget: int
    """Env steps of training; the issue's steps-to-0.9 target is this budget."""
    kwargs: dict[str, Any] = field(default_factory=dict)
    horizon: int | None = None
    needs: str | None = None
    """The package the env comes from (skipped when it is not installed)."""
    wall_target_s: float | None = None


SUITE = {
    "point-01": Case("benchmarks.point_env:PointGoalEnv", 20_000, horizon=50),
    "bitflip-sb3-n10": Case(SB3_BITS, 20_000, {"n_bits": 10}, 10, "stable_baselines3"),
    "bitflip-sb3-n10-continuous": Case(
        SB3_BITS, 20_000, {"n_bits": 10, "continuous": True}, 10, "stable_baselines3"
    ),
    "bitflip-sb3-n10-discrete-obs": Case(
        SB3_BITS, 20_000, {"n_bits": 10, "discrete_obs_space": True}, 10, "stable_baselines3"
    ),
    "panda-reach": Case("panda_gym:PandaReach-v3", 5_000, needs="panda_gym", wall_target_s=300),
    "pointmaze-umaze": Case("PointMaze_UMaze-v3", 40_000),
}
THRESHOLD = 0.9


def train_args(case: Case, seed: int, extra: list[str]) -> list[str]:
    args = ["--env", case.env, "--total-steps", str(case.budget), "--seed", str(seed), *extra]
    args += ["--progress", "lines"]
    if case.kwargs:
        args += ["--env-kwargs", json.dumps(case.kwargs)]
    if case.horizon is not None:
        args += ["--horizon", str(case.horizon)]
    return args


def run_case(
    name: str, case: Case, seed: int, runs: Path, extra: list[str], tag: str
) -> dict[str, Any]:
    if case.needs and importlib.util.find_spec(case.needs) is None:
        return {"skipped": f"{case.needs} is not installed (pip install -e '.[bench]')"}
    out = runs / name
    start = time.perf_counter()
    run_train(out, train_args(case, seed, extra))
    wall = time.perf_counter() - start
    rows = list(csv.DictReader(open(out / "progress.csv", newline="")))  # noqa: SIM115
    (RESULTS / "goal_envs").mkdir(parents=True, exist_ok=True)
    shutil.copy(out / "progress.csv", RESULTS / "goal_envs" / f"{name}{tag}.csv")
    final = evaluate(out)
    hit = next((r for r in rows if float(r["eval_success_rate"]) >= THRESHOLD), None)
    steps = None if hit is None else int(hit["env_steps"])
    seconds = None if hit is None else float(hit["wall_seconds"])
    log = (out / "train.log").read_text().splitlines()
    startup = next(line for line in log if line.startswith("env "))
    met = steps is not None and steps <= case.budget
    if case.wall_target_s is not None:
        met = met and seconds is not None and seconds <= case.wall_target_s
    return {
        "env": case.env,
        "env_kwargs": case.kwargs,
        "extra_flags": extra,
        "horizon": case.horizon,
        "budget_steps": case.budget,
        "steps_to_0.9": steps,
        "steps_to_0.9_held": held_from(rows),
        "seconds_to_0.9": seconds,
        "wall_target_s": case.wall_target_s,
        "final_success_100": final,
        "best_eval_success": max(float(r["eval_success_rate"]) for r in rows),
        "evaluations": len(rows),
        "updates": int(rows[-1]["updates"]),
        "train_wall_s": round(wall, 1),
        "target_met": met,
        "startup_line": startup,
    }


def held_from(rows: list[dict[str, str]]) -> int | None:
    """Env steps of the first evaluation from which every later one is >= 0.9 (a 10-episode
    evaluation can touch 0.9 once and fall back), or None."""
    held = None
    for row in rows:
        if float(row["eval_success_rate"]) < THRESHOLD:
            held = None
        elif held is None:
            held = int(row["env_steps"])
    return held


def evaluate(out: Path) -> float:
    cmd = [sys.executable, "-m", "hindsight", "eval", str(out), "--episodes", "100", "--json"]
    result = subprocess.run(cmd, capture_output=True, text=True, check=True)
    return float(json.loads(result.stdout.strip().splitlines()[-1])["success_rate"])


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="+", choices=list(SUITE), help="run only these envs")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--runs", default="runs/goal_envs", help="where the run directories go")
    parser.add_argument("--budget", type=int, help="env steps of every run (default: each env's)")
    parser.add_argument("--tag", default="", help="name the variant's summary and CSVs")
    parser.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="a non-default setting"
    )
    args = parser.parse_args(argv)
    tag = f"-{args.tag}" if args.tag else ""
    extra = [item for pair in args.set for item in ("--set", pair)]
    summary_path = RESULTS / f"goal_envs{tag}.json"
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    summary.setdefault("envs", {})
    for name in args.only or list(SUITE):
        case = SUITE[name]
        if args.budget:
            case = dataclasses.replace(case, budget=args.budget)
        figures = run_case(
            name, case, args.seed, Path(args.runs) / (args.tag or "default"), extra, tag
        )
        summary["envs"][name] = {"seed": args.seed, **figures}
        summary_path.parent.mkdir(parents=True, exist_ok=True)
        summary_path.write_text(json.dumps(summary, indent=2) + "\n")  # after every env
        print(json.dumps({name: figures}), flush=True)
    print(json.dumps(summary))


if __name__ == "__main__":
    main()

"""Goal envs nobody here tuned for, trained with the defaults only.

Each env of the suite is one `hindsight train` run per seed with no preset and no learning flag:
only the env, its budget, the seed and `--horizon` where the env has no time limit of its own.
Afterwards `hindsight eval` runs 50 deterministic episodes, the final eval. Per seed the summary
keeps the curve (the 10-episode evaluation about every 2,000 env steps), the env steps (and wall
seconds) of the first evaluation at >= 0.9 and the step from which every evaluation stays there,
the final success, env steps/s with the machine and the load average during the run. Per env it
gives the mean final success over the seeds and whether the target is met: a mean of at least
3 seeds at or above the case's target, within its budget (and its wall-clock target where it has
one); a case without a target reports its curves and best figures only. progress.csv of each
run is copied to benchmarks/results/goal_envs/NAME_sSEED.csv, the summary to
benchmarks/results/goal_envs.json. Each run is merged into the summary as it ends, so the suite
can be run an env and a seed at a time, in several sittings, and still make one JSON: a finished
seed is summarized again, not retrained (delete its run directory to retrain it), and a stopped
one continues from its checkpoint when the same command is run again.

    python -m benchmarks.goal_envs                             # the whole suite, seed 0
    python -m benchmarks.goal_envs --envs pointmaze-medium --seeds 0,1,2
    python -m benchmarks.goal_envs --envs panda-push --seeds 1 --summarize-only  # a finished run
    python -m benchmarks.goal_envs --envs point-01 --budget 10000 --tag ratio1 \
        --set updates_per_step=1                               # an alternative default

The panda envs need the bench extra (panda-gym), the bit-flipping ones stable-baselines3; an env
whose package is missing is reported as skipped. Wall seconds depend on the machine and its load.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import importlib.util
import json
import os
import re
import shutil
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path
from statistics import mean
from typing import Any

from benchmarks.common import (
    RESULTS,
    evaluate,
    record_machine,
    recorded_machine,
    resume_train,
    start_train,
)

SB3_BITS = "stable_baselines3.common.envs.bit_flipping_env:BitFlippingEnv"
THRESHOLD = 0.9
FINAL_EPISODES = 50
MIN_SEEDS = 3
"""Seeds a target is judged on: the mean of fewer says nothing yet."""
LOAD_EVERY_S = 30.0
ARGS_FILE = "suite_args.json"
"""The train arguments a run was started with: a stopped run continues only with the same."""
CHECKPOINT = "checkpoint.pt"


@dataclass(frozen=True)
class Case:
    env: str
    budget: int
    """Env steps of each training run."""
    target: float | None = THRESHOLD
    """The mean final success over seeds the budget must reach; None: curves and best only."""
    kwargs: dict[str, Any] = field(default_factory=dict)
    horizon: int | None = None
    needs: str | None = None
    """The package the env comes from (skipped when it is not installed)."""
    wall_target_s: float | None = None
    """Wall seconds to the first evaluation at >= 0.9, on every seed."""


def bits(**kwargs: Any) -> Case:
    """Stable-Baselines3's bit flipping with 10 bits, in one of its variants."""
    return Case(
        SB3_BITS, 20_000, kwargs={"n_bits": 10, **kwargs}, horizon=10, needs="stable_baselines3"
    )


SUITE = {
    "point-01": Case("benchmarks.point_env:PointGoalEnv", 20_000, horizon=50),
    "bitflip-sb3-n10": bits(),
    "bitflip-sb3-n10-continuous": bits(continuous=True),
    "bitflip-sb3-n10-discrete-obs": bits(discrete_obs_space=True),
    "panda-reach": Case("panda_gym:PandaReach-v3", 5_000, needs="panda_gym", wall_target_s=300),
    "pointmaze-umaze": Case("PointMaze_UMaze-v3", 40_000),
    "pointmaze-medium": Case("PointMaze_Medium-v3", 100_000),
    "panda-push": Case("panda_gym:PandaPush-v3", 300_000, needs="panda_gym"),
    "panda-pick-and-place": Case(
        "panda_gym:PandaPickAndPlace-v3", 300_000, target=None, needs="panda_gym"
    ),
    "hand-reach": Case("HandReach-v3", 200_000, target=None),
    "antmaze-umaze": Case("AntMaze_UMaze-v5", 300_000, target=None),
}


def train_args(case: Case, seed: int, extra: list[str]) -> list[str]:
    args = ["--env", case.env, "--total-steps", str(case.budget), "--seed", str(seed), *extra]
    # A seed stopped between sittings continues bit for bit (its replay storage is kept).
    args += ["--progress", "lines", "--save-storage"]
    if case.kwargs:
        args += ["--env-kwargs", json.dumps(case.kwargs)]
    if case.horizon is not None:
        args += ["--horizon", str(case.horizon)]
    return args


def train(out: Path, args: list[str]) -> None:
    """Train `out` to its budget: a fresh run, or a stopped one continued from its checkpoint
    when it was started with the same arguments. The 1-minute load average goes to
    OUT/load.csv every LOAD_EVERY_S seconds while it trains; a failed run raises."""
    saved = out / ARGS_FILE
    if (out / CHECKPOINT).exists() and saved.exists():
        if json.loads(saved.read_text()) != args:
            raise SystemExit(f"{out} was started with other arguments; delete it to start again")
        print(f"{out.name}: continuing from its checkpoint", flush=True)
        proc = resume_train(out, ["--progress", "lines"])
    else:
        proc = start_train(out, args)
        saved.write_text(json.dumps(args) + "\n")
    code = wait_sampling_load(proc, out / "load.csv")
    if code > 128:
        raise SystemExit(
            f"{out.name} stopped by signal {code - 128}; the same command continues it"
        )
    if code != 0:
        raise SystemExit(f"training failed (exit {code}); see {out / 'train.log'}")
    record_machine(out, torch_threads=1)


def wait_sampling_load(proc: subprocess.Popen[bytes], path: Path) -> int:
    """Wait for `proc`, appending the 1-minute load average to `path` meanwhile."""
    new = not path.exists()
    with open(path, "a") as load:
        if new:
            load.write("unix_time,load_1min\n")
        while True:
            load.write(f"{time.time():.0f},{os.getloadavg()[0]:.2f}\n")
            load.flush()
            try:
                return proc.wait(timeout=LOAD_EVERY_S)
            except subprocess.TimeoutExpired:
                continue


def final_eval(out: Path) -> float:
    """The final FINAL_EPISODES-episode success, evaluated once and kept in the run dir."""
    path = out / f"final_eval_{FINAL_EPISODES}.json"
    if not path.exists():
        path.write_text(json.dumps(evaluate(out, FINAL_EPISODES)) + "\n")
    return float(json.loads(path.read_text())["success_rate"])


def trained_flags(out: Path, extra: list[str]) -> list[str]:
    """The learning flags `out` was trained with, as its ARGS_FILE recorded them (a run
    summarized by another command keeps its own); `extra` for a run without the file."""
    saved = out / ARGS_FILE
    if not saved.exists():
        return extra
    args = json.loads(saved.read_text())
    return args[args.index("--seed") + 2 : args.index("--progress")]  # see train_args


def seed_figures(out: Path, case: Case, extra: list[str]) -> dict[str, Any]:
    """One finished run's figures, read from its run directory."""
    rows = list(csv.DictReader(open(out / "progress.csv", newline="")))  # noqa: SIM115
    curve = [[int(r["env_steps"]), float(r["eval_success_rate"])] for r in rows]
    hit = next((r for r in rows if float(r["eval_success_rate"]) >= THRESHOLD), None)
    log = (out / "train.log").read_text().splitlines()
    last = rows[-1]
    return {
        "budget_steps": case.budget,
        "extra_flags": trained_flags(out, extra),
        "env_steps": int(last["env_steps"]),
        "final_success_50": final_eval(out),
        "best_eval_success": max(rate for _, rate in curve),
        "steps_to_0.9": None if hit is None else int(hit["env_steps"]),
        "steps_to_0.9_held": held_from(rows),
        "seconds_to_0.9": None if hit is None else float(hit["wall_seconds"]),
        "train_wall_s": float(last["wall_seconds"]),
        "env_steps_per_s": round(int(last["env_steps"]) / float(last["wall_seconds"]), 1),
        "machine": {**run_machine(out), "load_during_run": load_during(out)},
        "updates": int(last["updates"]),
        "curve": curve,
        "startup_line": next(line for line in log if line.startswith("env ")),
    }


def run_machine(out: Path) -> dict[str, Any]:
    """The machine `out` trained on, as recorded when its training ended; a run trained
    before runs recorded it gets the record at its first summary, kept from then on."""
    if recorded_machine(out) is None:
        record_machine(out, torch_threads=1)
    return recorded_machine(out) or {}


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


def load_during(out: Path) -> dict[str, Any] | None:
    """Mean and max of the 1-minute load average sampled while the run trained, or None for
    a run trained without sampling."""
    path = out / "load.csv"
    if not path.exists():
        return None
    loads = [float(r["load_1min"]) for r in csv.DictReader(open(path, newline=""))]  # noqa: SIM115
    if not loads:
        return None
    return {"mean_1min": round(mean(loads), 2), "max_1min": max(loads), "samples": len(loads)}


def env_entry(case: Case, seeds: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The env's summary over its seeds; only seeds trained for the case's budget count."""
    counted = {s: f for s, f in seeds.items() if f.get("budget_steps") == case.budget}
    finals = [f["final_success_50"] for f in counted.values() if "final_success_50" in f]
    entry: dict[str, Any] = {
        "env": case.env,
        "env_kwargs": case.kwargs,
        "horizon": case.horizon,
        "budget_steps": case.budget,
        "target": case.target,
        "wall_target_s": case.wall_target_s,
        "final_episodes": FINAL_EPISODES,
        "seeds_counted": sorted(counted, key=int),
        "final_success_50": seed_values(counted, "final_success_50"),
        "mean_final_success_50": round(mean(finals), 4) if finals else None,
        "best_eval_success": max((f["best_eval_success"] for f in counted.values()), default=None),
        "env_steps_per_s": seed_values(counted, "env_steps_per_s"),
    }
    entry["target_met"] = target_met(case, list(counted.values()), finals)
    entry["seeds"] = dict(sorted(seeds.items(), key=lambda item: int(item[0])))
    return entry


def seed_values(seeds: dict[str, dict[str, Any]], key: str) -> dict[str, Any]:
    """{seed: figure} for the seeds that have the figure."""
    return {seed: figures[key] for seed, figures in seeds.items() if key in figures}


def target_met(case: Case, seeds: list[dict[str, Any]], finals: list[float]) -> bool | None:
    """None while fewer than MIN_SEEDS seeds have a final eval, or for a case without a target."""
    if case.target is None or len(finals) < MIN_SEEDS:
        return None
    met = mean(finals) >= case.target
    if case.wall_target_s is not None:
        seconds = [f.get("seconds_to_0.9") for f in seeds]
        met = met and all(s is not None and s <= case.wall_target_s for s in seconds)
    return met


def seeds_of(entry: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """An env entry's per-seed figures; an entry of one run without a seeds table (written
    before the suite kept several) is that run's seed."""
    if "seeds" in entry:
        return dict(entry["seeds"])
    if "seed" not in entry:
        return {}
    figures = {k: v for k, v in entry.items() if k != "seed"}
    return {str(entry["seed"]): figures}


def record(path: Path, name: str, case: Case, seed: int, figures: dict[str, Any]) -> None:
    """Merge one seed's figures into the summary at `path`, re-read just before writing so
    that suites run side by side or in turn keep each other's entries."""
    summary = json.loads(path.read_text()) if path.exists() else {}
    envs = summary.setdefault("envs", {})
    seeds = seeds_of(envs.get(name, {}))
    seeds[str(seed)] = figures
    envs[name] = env_entry(case, seeds)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(dumps(summary))


def dumps(summary: dict[str, Any]) -> str:
    """Indented JSON with each curve point `[env_steps, success]` on one line."""
    text = json.dumps(summary, indent=2)
    return re.sub(r"\[\s+(-?[\d.e+-]+),\s+(-?[\d.e+-]+)\s+\]", r"[\1, \2]", text) + "\n"


def run_seed(name: str, case: Case, seed: int, args: argparse.Namespace) -> dict[str, Any]:
    extra = [item for pair in args.set for item in ("--set", pair)]
    out = Path(args.runs) / (args.tag or "default") / f"{name}_s{seed}"
    if not finished(out, case):
        if args.summarize_only:
            raise SystemExit(f"{out} holds no run trained to its {case.budget} env steps")
        train(out, train_args(case, seed, extra))
    (RESULTS / "goal_envs").mkdir(parents=True, exist_ok=True)
    tag = f"-{args.tag}" if args.tag else ""
    shutil.copy(out / "progress.csv", RESULTS / "goal_envs" / f"{name}{tag}_s{seed}.csv")
    return seed_figures(out, case, extra)


def finished(out: Path, case: Case) -> bool:
    """Whether `out` holds a run whose last evaluation is at the case's budget."""
    if not (out / "progress.csv").exists():
        return False
    rows = list(csv.DictReader(open(out / "progress.csv", newline="")))  # noqa: SIM115
    return bool(rows) and int(rows[-1]["env_steps"]) >= case.budget


def parse_seeds(text: str) -> list[int]:
    """`0,1,2` -> [0, 1, 2], or a one-line error naming the flag."""
    try:
        seeds = [int(part) for part in text.split(",") if part.strip()]
    except ValueError:
        seeds = []
    if not seeds or min(seeds) < 0:
        raise SystemExit(f"--seeds takes comma-separated non-negative integers; got {text!r}")
    return seeds


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--envs", "--only", nargs="+", metavar="NAME", help="these envs only")
    parser.add_argument(
        "--seeds", "--seed", type=parse_seeds, default=[0], help="comma-separated, e.g. 0,1,2"
    )
    parser.add_argument("--runs", default="runs/goal_envs", help="where the run directories go")
    parser.add_argument("--budget", type=int, help="env steps of every run (default: each env's)")
    parser.add_argument("--tag", default="", help="name the variant's summary and CSVs")
    parser.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="a non-default setting"
    )
    parser.add_argument(
        "--summarize-only",
        action="store_true",
        help="train nothing: merge the runs already in --runs into the summary",
    )
    return parser


def main(argv: list[str] | None = None) -> None:
    parser = build_parser()
    args = parser.parse_args(argv)
    names = args.envs or list(SUITE)
    unknown = [name for name in names if name not in SUITE]
    if unknown:
        parser.exit(2, f"unknown env {', '.join(unknown)}; the suite has {', '.join(SUITE)}\n")
    summary_path = RESULTS / f"goal_envs{'-' + args.tag if args.tag else ''}.json"
    for name in names:
        case = SUITE[name]
        if args.budget:
            case = dataclasses.replace(case, budget=args.budget)
        if case.needs and importlib.util.find_spec(case.needs) is None:
            print(f"{name}: skipped, {case.needs} is not installed (pip install -e '.[bench]')")
            continue
        for seed in args.seeds:
            figures = run_seed(name, case, seed, args)
            record(summary_path, name, case, seed, figures)
            brief = {k: v for k, v in figures.items() if k not in ("curve", "startup_line")}
            print(json.dumps({name: {"seed": seed, **brief}}), flush=True)


if __name__ == "__main__":
    main()

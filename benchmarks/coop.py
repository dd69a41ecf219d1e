"""DDPG+HER vs PPO alone vs PPO+DDPG cooperation (v1, v2) on ReacherGoal-v0.

    python -m benchmarks.coop                         # 4 arms x seeds 0 1 2, 20k steps each
    python -m benchmarks.coop --arms ddpg ppo coop_v1 coop_v2 coop_v1_std037  # + narrow PPO
    python -m benchmarks.coop --arms ddpg coop_v1 --seeds 0 --steps 5000

Every arm gets the same env-step budget and 3 x 64 networks (the HER paper's size); for each
seed the arms run one after another (so slow drift in machine load hits all alike), one run
at a time. Per run: success of the final policy on 100 fresh episodes (`hindsight eval`; for
coop that is DDPG's actor), the best per-epoch eval, env steps of the first eval >= 0.5 and
>= 0.9, wall seconds; for coop also PPO's own final eval. A finished run is kept in
runs/coop/ARM_sSEED/result.json and not rerun. Writes benchmarks/results/coop_reacher.json
with every run, the per-arm medians and DDPG's steps over coop's, the ratio behind the claim
that cooperation learns 3x faster (the REWheeler write-up, "Experimental techniques for
Reinforcement Learning").
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import statistics
from pathlib import Path
from typing import Any

from benchmarks.common import evaluate, run_train, write_result

RUNS = Path("runs") / "coop"
NETS = "[64,64,64]"
BASE = [
    *("--env", "ReacherGoal-v0", "--progress", "lines", "--set", "cycles_per_epoch=10"),
    *("--set", "eval_episodes=10", "--set", "buffer_size=200000"),
    *("--set", "updates_per_cycle=40"),  # the schedule its results were measured with
]
"""One epoch = 10 cycles; with 2 envs that is 1000 env steps between evaluations."""
DDPG = ["--num-envs", "2", "--set", f"ddpg.hidden_sizes={NETS}"]
COOP = [*DDPG, "--algo", "coop", "--set", f"ppo.hidden_sizes={NETS}"]
ARMS: dict[str, list[str]] = {
    "ddpg": [*DDPG, "--algo", "ddpg"],
    # PPO alone: the usual PPO rollout of several envs (8 x 50 = 400 steps per round).
    "ppo": [
        *("--algo", "ppo", "--num-envs", "8", "--set", f"ppo.hidden_sizes={NETS}"),
        *("--set", "cycles_per_epoch=3"),  # 1200 env steps between evaluations
    ],
    "coop_v1": [*COOP, "--set", "coop.mode=v1"],
    "coop_v2": [*COOP, "--set", "coop.mode=v2"],
    # v1 with a narrower PPO explorer: std 0.37 before tanh instead of 1 (closer to DDPG's
    # own 0.2 noise), to see whether PPO's wide default noise is what slows coop down.
    "coop_v1_std037": [*COOP, "--set", "coop.mode=v1", "--set", "ppo.init_log_std=-1"],
}


def first_hit(rows: list[dict[str, str]], threshold: float) -> int | None:
    hit = next((r for r in rows if float(r["eval_success_rate"]) >= threshold), None)
    return int(hit["env_steps"]) if hit else None


def run_arm(arm: str, seed: int, steps: int) -> dict[str, Any]:
    out = RUNS / f"{arm}_s{seed}"
    done = out / "result.json"
    if done.exists():
        cached: dict[str, Any] = json.loads(done.read_text())
        if cached["budget"] == steps:
            return cached
    args = [*BASE, *ARMS[arm], "--total-steps", str(steps), "--seed", str(seed)]
    run_train(out, args)
    with open(out / "progress.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    result = {
        "arm": arm,
        "seed": seed,
        "budget": steps,
        "final_success_100": evaluate(out, 100)["success_rate"],
        "best_eval_success": max(float(r["eval_success_rate"]) for r in rows),
        "steps_to_0.5": first_hit(rows, 0.5),
        "steps_to_0.9": first_hit(rows, 0.9),
        "env_steps": int(rows[-1]["env_steps"]),
        "wall_seconds": float(rows[-1]["wall_seconds"]),
    }
    if "eval_success_rate_ppo" in rows[-1]:
        result["ppo_final_eval"] = float(rows[-1]["eval_success_rate_ppo"])
        result["ppo_best_eval"] = max(float(r["eval_success_rate_ppo"]) for r in rows)
    done.write_text(json.dumps(result))
    return result


def median_steps(values: list[int | None]) -> float | None:
    """Median with runs that never got there counted as slowest; None if most never did."""
    med = statistics.median(math.inf if v is None else v for v in values)
    return None if math.isinf(med) else med


def medians(runs: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    table: dict[str, dict[str, Any]] = {}
    for arm in dict.fromkeys(r["arm"] for r in runs):
        mine = [r for r in runs if r["arm"] == arm]
        table[arm] = {
            "seeds": len(mine),
            "median_final_success_100": statistics.median(r["final_success_100"] for r in mine),
            "median_best_eval": statistics.median(r["best_eval_success"] for r in mine),
            **{
                f"median_steps_to_{t}": median_steps([r[f"steps_to_{t}"] for r in mine])
                for t in ("0.5", "0.9")
            },
            "reached_0.9": f"{sum(r['steps_to_0.9'] is not None for r in mine)}/{len(mine)}",
            "median_wall_seconds": statistics.median(r["wall_seconds"] for r in mine),
        }
        if "ppo_final_eval" in mine[0]:
            table[arm]["median_ppo_final_eval"] = statistics.median(
                r["ppo_final_eval"] for r in mine
            )
    return table


def speedups(table: dict[str, dict[str, Any]]) -> dict[str, float | None]:
    """The 3x claim in numbers: DDPG's median steps to a threshold over coop's."""
    ratios: dict[str, float | None] = {}
    for arm in (a for a in table if a.startswith("coop")):
        for t in ("0.5", "0.9"):
            key = f"median_steps_to_{t}"
            base, mine = table.get("ddpg", {}).get(key), table.get(arm, {}).get(key)
            ratios[f"ddpg_over_{arm}_steps_to_{t}"] = (
                round(base / mine, 2) if base is not None and mine is not None else None
            )
    return ratios


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--arms", nargs="+", choices=sorted(ARMS), default=list(ARMS)[:4])
    parser.add_argument("--steps", type=int, default=20_000, help="env steps per run")
    opts = parser.parse_args()
    runs = []
    for seed in opts.seeds:
        for arm in opts.arms:
            runs.append(run_arm(arm, seed, opts.steps))
            print(json.dumps(runs[-1]), flush=True)
    table = medians(runs)
    write_result(
        "coop_reacher",
        {
            "steps_per_run": opts.steps,
            "arms": {arm: ARMS[arm] for arm in opts.arms},
            "medians": table,
            "speedup": speedups(table),
            "runs": runs,
        },
    )


if __name__ == "__main__":
    main()

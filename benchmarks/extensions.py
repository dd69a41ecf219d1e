"""Ablations of the replay options, each against plain HER run back to back.

    python -m benchmarks.extensions NAME [--env bitflip30] [--seeds 0 1 2]

NAME is one of nstep, floating, lambda, multi_reward, prioritized, fresh, or all (every
option, sharing one plain-HER baseline per seed). For each seed the baseline and then every
setting run one after the other, so slow phases of a shared machine hit all of them alike.
Each run is a `hindsight train` process from the env's preset; its final policy is judged on
100 fresh episodes with `hindsight eval`. Writes benchmarks/results/extensions/ENV_NAME.csv
(one row per run) and ENV_NAME.md (the median table of docs/extensions.md); run directories
go to runs/extensions/.

The FetchPush rows are `python -m benchmarks.her_paper.extensions_push` (docs/extensions.md).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import statistics
from pathlib import Path
from typing import Any

from benchmarks.bitflip import first_hit, train_and_eval
from benchmarks.common import RESULTS

OUT = RESULTS / "extensions"
RUNS = Path("runs") / "extensions"

SETTINGS: dict[str, list[tuple[str, list[str]]]] = {
    "nstep": [
        ("n_step=3, goals all", ["replay.n_step=3"]),
        ("n_step=3, goals real", ["replay.n_step=3", "replay.n_step_goals=real"]),
        (
            "n_step=3, goals all, her_max_ratio=0.5",
            ["replay.n_step=3", "her.max_ratio=0.5"],
        ),
    ],
    "floating": [("floating, n_step=3", ["replay.n_step=3", "replay.n_step_mode=floating"])],
    "lambda": [
        ("lambda=0.7, n_step=3", ["replay.n_step=3", "replay.n_step_mode=lambda"]),
    ],
    "multi_reward": [("per_dimension", ["replay.reward_mode=per_dimension"])],
    "prioritized": [("alpha=0.6, beta=0.4", ["replay.prioritized=true"])],
    "fresh": [("fresh_frac=0.25", ["replay.fresh_frac=0.25"])],
}

NOT_IN_ALL = {"n_step=3, goals all, her_max_ratio=0.5"}
"""Settings that `all` skips to fit a small machine's budget; their own NAME runs them."""

ENVS: dict[str, dict[str, Any]] = {
    "bitflip30": {
        "preset": "bitflip",
        "args": ["--env-kwargs", json.dumps({"n_bits": 30})],
        "steps": 90_000,
        "minutes": 4.0,
    },
    "bitflip50": {
        "preset": "bitflip",
        "args": ["--env-kwargs", json.dumps({"n_bits": 50})],
        "steps": 800_000,
        "minutes": 8.0,
    },
    "mountaincar": {"preset": "mountaincar", "args": [], "steps": 200_000, "minutes": 8.0},
}
"""FetchPush is not here: its rows run as a HER-paper figure, resumable, 3 seeds at the Push
budget, against the fetch-push recipe (`python -m benchmarks.her_paper.extensions_push`)."""


def run_one(env: str, label: str, overrides: list[str], seed: int, opts: argparse.Namespace):
    spec = ENVS[env]
    slug = label.replace(" ", "").replace(",", "_").replace("=", "")
    out = RUNS / f"{env}_{slug}_s{seed}"
    args = [
        *spec["args"],
        *("--total-steps", str(opts.steps or spec["steps"]), "--seed", str(seed)),
        *("--set", f"time_limit_s={60 * (opts.minutes or spec['minutes'])}"),
        *(item for o in overrides for item in ("--set", o)),
    ]
    done = out / "ablation_row.json"  # a finished run is not repeated when the command reruns
    if done.exists():
        row: dict[str, Any] = json.loads(done.read_text())
        return row
    rows, final = train_and_eval(out, spec["preset"], args)
    hit = first_hit(rows, opts.threshold)
    row = {
        "env": env,
        "setting": label,
        "seed": seed,
        "steps_to_threshold": int(hit["env_steps"]) if hit else None,
        "wall_to_threshold": float(hit["wall_seconds"]) if hit else None,
        "final_success_100": final,
        "env_steps": int(rows[-1]["env_steps"]),
        "wall_seconds": float(rows[-1]["wall_seconds"]),
    }
    print(json.dumps(row), flush=True)
    done.write_text(json.dumps(row))
    return row


def median_or_miss(values: list[float | None]) -> str:
    """Median with runs that never reached the threshold counted as infinitely slow."""
    reached = sum(v is not None for v in values)
    med = statistics.median([math.inf if v is None else v for v in values])
    text = "not reached" if math.isinf(med) else f"{med:,.0f}" if med >= 100 else f"{med:.1f}"
    return text if reached == len(values) else f"{text} ({reached}/{len(values)} reached)"


def table(rows: list[dict[str, Any]], names: list[str], threshold: float) -> str:
    lines = [
        f"| option | setting | seeds | steps to {threshold} | wall s to {threshold} | "
        "final success (100 ep.) |",
        "|---|---|---|---|---|---|",
    ]
    groups = [("plain HER", "baseline")] + [(n, label) for n in names for label, _ in SETTINGS[n]]
    for name, label in groups:
        mine = [r for r in rows if r["setting"] == label]
        if not mine:
            continue
        finals = statistics.median(r["final_success_100"] for r in mine)
        lines.append(
            f"| {name} | {label} | {len(mine)} | "
            f"{median_or_miss([r['steps_to_threshold'] for r in mine])} | "
            f"{median_or_miss([r['wall_to_threshold'] for r in mine])} | {finals:.2f} |"
        )
    seeds = sorted({r["seed"] for r in rows})
    lines.append(f"\nMedian of seeds {seeds}; raw runs in the CSV beside this table.")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("name", choices=[*SETTINGS, "all"])
    parser.add_argument("--env", choices=list(ENVS), default="bitflip30")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--steps", type=int, default=0, help="env-step budget (0: the env's)")
    parser.add_argument("--minutes", type=float, default=0.0, help="wall cap per run")
    parser.add_argument("--threshold", type=float, default=0.9)
    opts = parser.parse_args()
    names = list(SETTINGS) if opts.name == "all" else [opts.name]
    rows: list[dict[str, Any]] = []
    OUT.mkdir(parents=True, exist_ok=True)
    stem = OUT / f"{opts.env}_{opts.name}"
    for seed in opts.seeds:
        rows.append(run_one(opts.env, "baseline", [], seed, opts))
        for name in names:
            for label, overrides in SETTINGS[name]:
                if opts.name == "all" and label in NOT_IN_ALL:
                    continue
                rows.append(run_one(opts.env, label, overrides, seed, opts))
        with open(stem.with_suffix(".csv"), "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
        stem.with_suffix(".md").write_text(table(rows, names, opts.threshold))
    print(stem.with_suffix(".md").read_text())


if __name__ == "__main__":
    main()

"""Where a FetchPickAndPlace policy fails: success by goal height, and how often it lifts the box.

Half of PickAndPlace's goals lie on the table, half up to 45 cm above it. A policy that only
learned to push scores about 0.5 while never lifting; this tells the two apart.

    python -m benchmarks.pick_heights RUN_DIR [RUN_DIR ...] [--episodes 100] [--name TAG]

Each run's final policy (`hindsight.load`) acts deterministically on `--episodes` fresh
episodes (reset seeds 10000 + i, the same for every run). Writes
benchmarks/results/pick_heights[_TAG].json and prints one line per run.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from benchmarks.common import RESULTS

ON_TABLE = 0.01
"""Goals less than 1 cm above the box's resting height count as on the table."""
LIFTED = 0.02
"""An episode lifted the box when it rose at least 2 cm above where it started."""
BANDS = ((0.01, 0.1), (0.1, 0.2), (0.2, 0.3), (0.3, 0.46))
"""Goal heights above the table (m) reported separately."""
SEED0 = 10_000


def score(run_dir: Path, episodes: int) -> dict[str, object]:
    import gymnasium_robotics

    import hindsight
    from hindsight.envs import horizon_of

    gym.register_envs(gymnasium_robotics)
    policy = hindsight.load(run_dir)
    env = gym.make("FetchPickAndPlace-v4")
    horizon = horizon_of(env)
    rows = []
    for i in range(episodes):
        obs, _ = env.reset(seed=SEED0 + i)
        rest = obs["achieved_goal"][2]
        height = obs["desired_goal"][2] - rest
        top, info = rest, dict[str, Any]()
        for _ in range(horizon):
            obs, _, _, _, info = env.step(policy.act(obs))
            top = max(top, obs["achieved_goal"][2])
        rows.append((height, float(info["is_success"]), top - rest))
    env.close()
    a = np.array(rows)
    table = a[:, 0] < ON_TABLE

    def rate(mask: np.ndarray, col: int = 1) -> float | None:
        return round(float(a[mask, col].mean()), 3) if mask.any() else None

    bands = {}
    for lo, hi in BANDS:
        m = (a[:, 0] >= lo) & (a[:, 0] < hi)
        bands[f"{lo:.2f}-{hi:.2f} m"] = {"episodes": int(m.sum()), "success": rate(m)}
    return {
        "run": str(run_dir),
        "episodes": episodes,
        "success": rate(np.ones(len(a), bool)),
        "goals_on_table": int(table.sum()),
        "success_on_table": rate(table),
        "success_in_air": rate(~table),
        "lifted_share_in_air_goals": round(float((a[~table, 2] > LIFTED).mean()), 3)
        if (~table).any()
        else None,
        "success_by_goal_height": bands,
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", type=Path, help="run directories of PickAndPlace runs")
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--name", default="", help="suffix of the results file")
    args = p.parse_args()
    torch.set_num_threads(1)
    out = []
    for run in args.runs:
        r = score(run, args.episodes)
        out.append(r)
        print(
            f"{run.name}: success {r['success']}  on the table {r['success_on_table']}  "
            f"in the air {r['success_in_air']}  lifted (air goals) "
            f"{r['lifted_share_in_air_goals']}",
            flush=True,
        )
    path = RESULTS / f"pick_heights{'_' + args.name if args.name else ''}.json"
    path.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()

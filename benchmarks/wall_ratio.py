"""Wall time to a success threshold for two recipes on one machine: measured steps to the
threshold (machine-free, from learning runs that may have shared the cores) times the quiet
env steps per second of each recipe, both rates timed back to back by benchmarks.cores.

    python -m benchmarks.wall_ratio --new fetch_fetchpush-proc.json \
        --new-rate cores_fetchpush-quiet-ways-b.json:process_1thread \
        --old-steps 356000 --old-rate cores_fetchpush-quiet-ways-3x256-b.json:sync_2threads \
        --name fetchpush

Learning runs are judged in steps and run two at a time, so their own wall seconds are those of
a loaded machine; this is the figure a quiet machine gives, and it says how it was made. Paths
are relative to --results. Writes benchmarks/results/wall_ratio_<name>.json.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from benchmarks.common import RESULTS


def rate(results: Path, spec: str) -> dict[str, Any]:
    """`FILE:WAY` of a benchmarks.cores result -> that way's env steps/s, with its source."""
    name, _, way = spec.partition(":")
    data = json.loads((results / name).read_text())
    if way not in data["ways"]:
        raise SystemExit(f"{name} has no way {way!r}; it has {', '.join(data['ways'])}")
    figures = data["ways"][way]
    return {
        "source": spec,
        "preset": data["preset"],
        "env_steps_per_s": figures["env_steps_per_s"],
        "load_average_before": data.get("load_average_before"),
        "best_way": data.get("fastest"),
        "best_way_env_steps_per_s": data["ways"][data["fastest"]]["env_steps_per_s"]
        if data.get("fastest")
        else None,
    }


def wall_ratio(
    new_steps: int, new_rate: dict[str, Any], old_steps: int, old_rate: dict[str, Any]
) -> dict[str, Any]:
    """Seconds to the threshold of each recipe and old / new (above 1: the new one is faster)."""
    new_s = new_steps / new_rate["env_steps_per_s"]
    old_s = old_steps / old_rate["env_steps_per_s"]
    figures: dict[str, Any] = {
        "new": {"steps_to_threshold": new_steps, **new_rate, "seconds": round(new_s, 1)},
        "old": {"steps_to_threshold": old_steps, **old_rate, "seconds": round(old_s, 1)},
        "ratio_old_over_new": round(old_s / new_s, 3),
    }
    if old_rate.get("best_way_env_steps_per_s"):
        best_old = old_steps / old_rate["best_way_env_steps_per_s"]
        figures["ratio_against_old_best_way"] = round(best_old / new_s, 3)
    return figures


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--new", required=True, help="benchmarks.fetch JSON of the new recipe")
    parser.add_argument("--new-rate", required=True, help="CORES_JSON:WAY of the new recipe")
    parser.add_argument("--old-steps", type=int, required=True, help="old recipe's steps")
    parser.add_argument("--old-rate", required=True, help="CORES_JSON:WAY of the old recipe")
    parser.add_argument("--name", required=True)
    parser.add_argument("--results", default=str(RESULTS))
    args = parser.parse_args()
    results = Path(args.results)
    fetch = json.loads((results / args.new).read_text())
    steps = fetch["median_steps_to_threshold"]
    if steps is None:
        raise SystemExit(f"{args.new}: the median seed never reached the threshold")
    figures = wall_ratio(
        int(steps), rate(results, args.new_rate), args.old_steps, rate(results, args.old_rate)
    )
    figures["new"]["source_steps"] = (
        f"{args.new} (median of seeds {[s['seed'] for s in fetch['seeds']]})"
    )
    figures["threshold"] = fetch["threshold"]
    (results / f"wall_ratio_{args.name}.json").write_text(json.dumps(figures, indent=2) + "\n")
    print(json.dumps(figures))


if __name__ == "__main__":
    main()

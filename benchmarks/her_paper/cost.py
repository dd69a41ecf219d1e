"""The compute the whole matrix needs: runs and env steps of every figure at its planned
budget (each figure's default variants and seeds), and core-hours at given single-core
throughputs (env steps per second per run).

    python -m benchmarks.her_paper.cost --rates 100 150 200

A run whose complete arguments an earlier figure in the table already plans is shared, not
trained again (`markers.share_finished`): it is counted under "shared" and not in the env steps
or core-hours. One run uses one core (torch_threads=1, one process), except the 8-worker
FetchSlide run's one process on 2 threads, doing 8 workers' arithmetic; its env steps are
counted the same way (it steps the 16 envs of 8 workers of 2).
"""

from __future__ import annotations

import argparse

from benchmarks.her_paper import (
    experiment,
    extensions_push,
    multi_goal,
    shaped_reward,
    single_goal,
    slide_8workers,
    strategies,
)

FIGURES = (
    multi_goal.FIGURE,
    single_goal.FIGURE,
    shaped_reward.FIGURE,
    strategies.FIGURE,
    slide_8workers.FIGURE,
    extensions_push.FIGURE,
)


def matrix() -> list[tuple[str, int, int, int]]:
    """(figure, runs, runs shared with an earlier figure, env steps to train) at the
    planned budget and each figure's default variants and seeds."""
    rows: list[tuple[str, int, int, int]] = []
    seen: set[tuple[str, ...]] = set()
    for fig in FIGURES:
        runs = experiment.plan(fig, experiment.parser(fig).parse_args([]))
        new = [r for r in runs if r.args not in seen]
        seen.update(r.args for r in runs)
        rows.append((fig.name, len(runs), len(runs) - len(new), sum(r.total_steps for r in new)))
    return rows


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rates", type=float, nargs="+", default=[100.0], help="env steps/s per run")
    args = p.parse_args()
    rates = args.rates
    head = " | ".join(f"core-h at {r:g}/s" for r in rates)
    print(f"| figure | runs | shared | env steps | {head} |")
    print("|---" * (4 + len(rates)) + "|")
    total_runs = total_shared = total_steps = 0
    for name, runs, shared, steps in matrix():
        total_runs, total_shared = total_runs + runs, total_shared + shared
        total_steps += steps
        hours = " | ".join(f"{steps / r / 3600:.0f}" for r in rates)
        print(f"| {name} | {runs} | {shared} | {steps / 1e6:.2f}M | {hours} |")
    hours = " | ".join(f"**{total_steps / r / 3600:.0f}**" for r in rates)
    print(
        f"| **all** | **{total_runs}** | **{total_shared}** | **{total_steps / 1e6:.2f}M** | "
        f"{hours} |"
    )


if __name__ == "__main__":
    main()

"""The compute the whole matrix needs: runs and env steps of every figure at the issue's
budget, and core-hours at given single-core throughputs (env steps per second per run).

    python -m benchmarks.her_paper.cost --rates 25 100 209

One run uses one core (torch_threads=1, one process), except the seed report's 8 ranks, whose
total env steps are counted the same way (8 ranks of 2 envs do the steps of one 16-env run).
"""

from __future__ import annotations

import argparse

from benchmarks.her_paper import multi_goal, seed_report, shaped_reward, single_goal, strategies

FIGURES = (
    multi_goal.FIGURE,
    single_goal.FIGURE,
    shaped_reward.FIGURE,
    strategies.FIGURE,
    seed_report.FIGURE,
)


def matrix() -> list[tuple[str, int, int]]:
    """(figure, runs, total env steps) at the issue's budget and seeds."""
    rows = []
    for fig in FIGURES:
        runs = len(fig.variants) * fig.seeds * len(fig.budgets)
        steps = len(fig.variants) * fig.seeds * sum(fig.budgets.values())
        rows.append((fig.name, runs, steps))
    return rows


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rates", type=float, nargs="+", default=[100.0], help="env steps/s per run")
    args = p.parse_args()
    rates = args.rates
    head = " | ".join(f"core-h at {r:g}/s" for r in rates)
    print(f"| figure | runs | env steps | {head} |")
    print("|---" * (3 + len(rates)) + "|")
    total_runs = total_steps = 0
    for name, runs, steps in matrix():
        total_runs, total_steps = total_runs + runs, total_steps + steps
        hours = " | ".join(f"{steps / r / 3600:.0f}" for r in rates)
        print(f"| {name} | {runs} | {steps / 1e6:.2f}M | {hours} |")
    hours = " | ".join(f"**{total_steps / r / 3600:.0f}**" for r in rates)
    print(f"| **all** | **{total_runs}** | **{total_steps / 1e6:.2f}M** | {hours} |")


if __name__ == "__main__":
    main()

"""Paper Figure 6 (section 4.5): goal strategies final / episode / random / future for
k in {1, 2, 4, 8, 16} (relabel_prob = k / (k + 1)), highest and average success per run,
mean and std over seeds; DDPG without HER as the dashed baseline.

    python -m benchmarks.her_paper.strategies --quick
    python -m benchmarks.her_paper.strategies --envs FetchPush-v4 --seeds 2 --minutes 2

"Highest" is the best evaluation of a run, "average" the mean over all its evaluations (the
area under its learning curve), each then averaged over seeds.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from benchmarks.her_paper import runner

STRATEGIES = ("final", "episode", "random", "future")
KS = (1, 2, 4, 8, 16)
BASELINE = runner.Variant("none", ("--strategy", "none"))
REDUCERS: tuple[tuple[str, Callable[..., Any]], ...] = (("highest", np.max), ("average", np.mean))

FULL = """full budget (the default without --quick / --steps / --minutes):
  3 tasks x (4 strategies x 5 k + no HER) x 5 seeds = 315 runs of 200 epochs x 40,000 env
  steps (8M steps); ~5 h per run on one core here.
quick: FetchReach-v4, k in {1, 4, 16}, 2 seeds, 1,500 steps per run, ~5 minutes, 2 jobs."""


def variants(ks: tuple[int, ...]) -> list[runner.Variant]:
    grid = [
        runner.Variant(f"{s}-k{k}", ("--strategy", s, "--replay-k", str(k)))
        for s in STRATEGIES
        for k in ks
    ]
    return [*grid, BASELINE]


def plot(name: str, runs: list[runner.Run], ks: tuple[int, ...], args: argparse.Namespace) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    by = runner.groups(runs)
    envs = list(dict.fromkeys(r.env for r in runs))
    fig, axes = plt.subplots(2, len(envs), figsize=(5 * len(envs), 7), squeeze=False)
    for col, env in enumerate(envs):
        for row, (label, reduce) in enumerate(REDUCERS):
            ax = axes[row][col]
            for strategy in STRATEGIES:
                per_k = [
                    reduce(runner.curves(by[(env, f"{strategy}-k{k}")])[1], axis=1) for k in ks
                ]
                mean = np.array([v.mean() for v in per_k])
                std = np.array([v.std() for v in per_k])
                ax.plot(ks, mean, marker="o", label=strategy)
                ax.fill_between(
                    ks, np.clip(mean - std, 0, 1), np.clip(mean + std, 0, 1), alpha=0.15
                )
            if (env, BASELINE.name) in by:
                base = reduce(runner.curves(by[(env, BASELINE.name)])[1], axis=1).mean()
                ax.axhline(base, color="k", ls="--", label="no HER")
            ax.set_xscale("log", base=2)
            ax.set_xticks(ks, [str(k) for k in ks])
            ax.set_ylim(-0.02, 1.02)
            ax.set_xlabel("k (relabeled goals per real goal)")
            ax.set_ylabel(f"{label} success rate")
            ax.set_title(env)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
    fig.suptitle("Goal strategies and k (paper Fig. 6)")
    fig.tight_layout()
    fig.savefig(args.out / f"{name}.png", dpi=100)
    plt.close(fig)


def main() -> None:
    p = runner.parser(__doc__.splitlines()[0], FULL)
    p.add_argument("--ks", type=int, nargs="+", help=f"values of k (default {KS})")
    args = p.parse_args()
    if args.variants:
        raise SystemExit("strategies.py runs its whole grid; choose it with --ks instead")
    ks = tuple(args.ks or ((1, 4, 16) if args.quick else KS))
    name = "strategies_quick" if args.quick else "strategies"
    envs, common = runner.train_args(args)
    seeds = args.seeds or (2 if args.quick else 5)
    runs = runner.plan(name, envs, variants(ks), seeds, args.out)
    print(f"{name}: {len(runs)} runs, {args.jobs} at a time; common: {' '.join(common)}")
    start = time.perf_counter()
    runner.execute(runs, common, args.jobs, args.skip_existing)
    runner.summarise(name, runs, args.out)
    plot(name, runs, ks, args)
    print(f"{name}: wrote {name}.png and {name}_summary.csv in {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()

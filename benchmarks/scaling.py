"""Throughput and learning of 1 vs 2 ranks (torch.distributed, gloo) on FetchPush, one machine.

    python -m benchmarks.scaling                      # preset fetch-push, 6 minutes per run
    python -m benchmarks.scaling --minutes 0.5 --set cycles_per_epoch=2   # smoke test

Each rank count runs `hindsight train --workers P` with the same per-rank config (envs, batch,
updates per cycle), so 2 ranks collect twice the env steps and average gradients over twice
the samples per update. Reports env steps/s, synchronous updates/s and gradient samples/s per
rank count, their 2-vs-1 ratio, where the time went (collect, update, eval per rank) and the
cost of one gradient all-reduce measured alone. Writes results/scaling.{csv,png,json}; the last
printed line is the JSON object.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import torch  # noqa: E402

from benchmarks.common import RESULTS, run_train, write_result  # noqa: E402
from hindsight.algos.common import mlp  # noqa: E402
from hindsight.distributed import spawn  # noqa: E402
from hindsight.envs import inspect_goal_env, make_env  # noqa: E402
from hindsight.runio.plots import read_progress  # noqa: E402
from hindsight.types import Reducer  # noqa: E402


def train_run(ranks: int, args: argparse.Namespace) -> dict[str, list[float]]:
    """One `hindsight train --workers ranks` run under the wall-time budget; its progress."""
    out = RESULTS / "runs" / f"scaling_{ranks}rank"
    cmd = ["--preset", args.preset, "--env", args.env, "--seed", str(args.seed)]
    cmd += ["--workers", str(ranks), "--set", f"time_limit_s={args.minutes * 60}"]
    cmd += ["--set", "total_steps=1000000000"]  # the wall budget decides
    for item in args.set:
        cmd += ["--set", item]
    run_train(out, cmd)
    return read_progress(out / "progress.csv")


def figures_of(ranks: int, data: dict[str, list[float]], batch: int) -> dict[str, float]:
    """Rates over the whole run (collect + update + eval), from rank 0's last progress row."""
    wall, steps, updates = data["wall_seconds"][-1], data["env_steps"][-1], data["updates"][-1]
    collect, update = sum(data["time_collect"]), sum(data["time_update"])
    return {
        "ranks": ranks,
        "env_steps_total": int(steps),
        "env_steps_per_rank": int(steps) // ranks,
        "wall_seconds": wall,
        "env_steps_per_s": steps / wall,
        "updates_per_s": updates / wall,
        "gradient_samples_per_s": updates * ranks * batch / wall,
        "collect_steps_per_s_per_rank": steps / ranks / collect,
        "ms_per_update": 1000 * update / updates,
        "eval_seconds": sum(data["time_eval"]),
        "final_success": data["eval_success_rate"][-1],
        "best_success": max(data["eval_success_rate"]),
    }


def _time_allreduce(params: list[torch.Tensor], calls: int, *, reducer: Reducer) -> float:
    torch.set_num_threads(1)
    for p in params:
        p.grad = torch.ones_like(p)
    reducer.average_gradients(params)
    start = time.perf_counter()
    for _ in range(calls):
        reducer.average_gradients(params)
    return (time.perf_counter() - start) / calls


def allreduce_ms_per_update(env_dims: tuple[int, int, int], hidden: list[int]) -> float:
    """Two ranks, one DDPG update's two gradient all-reduces (critic, actor), alone."""
    obs, goal, act = env_dims
    actor = list(mlp(obs + goal, hidden, act).parameters())
    critic = list(mlp(obs + goal + act, hidden, 1).parameters())
    params = [p.detach().clone() for p in actor + critic]
    return 1000 * spawn(_time_allreduce, 2, params, 200)


def plot(runs: dict[int, dict[str, list[float]]], path: Path, title: str) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for ranks, data in runs.items():
        label = f"{ranks} rank{'s' if ranks > 1 else ''}"
        axes[0].plot(data["env_steps"], data["eval_success_rate"], marker="o", ms=3, label=label)
        axes[1].plot(data["wall_seconds"], data["eval_success_rate"], marker="o", ms=3)
    axes[0].set_xlabel("total env steps (all ranks)")
    axes[1].set_xlabel("wall seconds")
    axes[0].set_ylabel("eval success rate")
    for ax in axes:
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
    axes[0].legend()
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def write_curves(runs: dict[int, dict[str, list[float]]], path: Path) -> None:
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["ranks", "env_steps", "wall_seconds", "updates", "eval_success_rate"])
        for ranks, data in runs.items():
            for row in zip(*(data[k] for k in ("env_steps", "wall_seconds", "updates")),
                           data["eval_success_rate"], strict=True):  # fmt: skip
                writer.writerow([ranks, int(row[0]), row[1], int(row[2]), row[3]])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="FetchPush-v4")
    parser.add_argument("--preset", default="fetch-push")
    parser.add_argument("--minutes", type=float, default=6.0, help="wall budget per run")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--set", action="append", default=[], help="passed to hindsight train")
    args = parser.parse_args()

    # Other processes on the machine distort the ratio; the 1-minute load average shows them
    # (about 1.0 per rank of ours when the machine is otherwise idle).
    runs, load = {}, {}
    for ranks in (1, 2):
        load[f"before_{ranks}rank"] = os.getloadavg()[0]
        runs[ranks] = train_run(ranks, args)
        load[f"end_{ranks}rank"] = os.getloadavg()[0]
    config = json.loads((RESULTS / "runs" / "scaling_1rank" / "config.json").read_text())
    info = inspect_goal_env(make_env(args.env))
    dims = (info.obs_dim, info.goal_dim, info.action_dim)
    comm_ms = allreduce_ms_per_update(dims, config["ddpg"]["hidden_sizes"])
    one, two = (figures_of(r, runs[r], config["batch_size"]) for r in (1, 2))
    RESULTS.mkdir(parents=True, exist_ok=True)
    write_curves(runs, RESULTS / "scaling.csv")
    plot(runs, RESULTS / "scaling.png", f"{args.env}: same per-rank config, 1 vs 2 ranks")
    figures = {
        "env": args.env,
        "preset": args.preset,
        "per_rank": {k: config[k] for k in ("num_envs", "batch_size", "updates_per_cycle")},
        "minutes_per_run": args.minutes,
        "one_rank": one,
        "two_ranks": two,
        "throughput_ratio": two["env_steps_per_s"] / one["env_steps_per_s"],
        "updates_per_s_ratio": two["updates_per_s"] / one["updates_per_s"],
        "allreduce_ms_per_update": comm_ms,
        "target_ratio": 1.6,
        "load_average_1min": load,
        "cpu_count": os.cpu_count(),
    }
    print(
        f"env steps/s: 1 rank {one['env_steps_per_s']:.0f}, 2 ranks {two['env_steps_per_s']:.0f}"
        f" -> {figures['throughput_ratio']:.2f}x; ms/update {one['ms_per_update']:.1f} vs "
        f"{two['ms_per_update']:.1f} (all-reduce alone {comm_ms:.2f})"
    )
    write_result("scaling", figures)


if __name__ == "__main__":
    main()

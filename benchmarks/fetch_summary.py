"""Summaries of Fetch benchmark runs, from the files in their run directories alone
(progress.csv, config.json, env.json, final_eval_100.json, machine.json), so a tag's seeds can
be summarised again whenever, and however many invocations trained them (benchmarks.fetch).
A seed whose run directory is gone (run directories are not committed) is summarised from what
an earlier summary recorded of it: its entry in fetch_TASK.json and its fetch_TASK_sN.csv.
"""

from __future__ import annotations

import csv
import json
import statistics
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from benchmarks.common import machine, recorded_machine  # noqa: E402
from benchmarks.flops import run_cost  # noqa: E402
from benchmarks.her_paper import stats  # noqa: E402
from hindsight.config import TrainConfig, presets, with_overrides  # noqa: E402
from hindsight.config.build import flatten  # noqa: E402
from hindsight.config.migrate import current_shape  # noqa: E402
from hindsight.runio.plots import read_progress  # noqa: E402

EPS = 1e-6
"""Rates are means of float32 flags: 0.9 may be stored as 0.89999998."""
RUN_KEYS = ("seed", "out", "progress", "time_limit_s", "save_storage")
"""Config keys that name or bound one run, not the recipe (left out of `overrides`)."""


def seed_figures(run: Path, threshold: float, final_success: float) -> dict[str, Any]:
    """One seed's entry from its progress.csv and its 100-episode final eval."""
    data = read_progress(run / "progress.csv")
    steps, wall = data["env_steps"], data["wall_seconds"]
    hit = next((i for i, s in enumerate(data["eval_success_rate"]) if s >= threshold - EPS), None)
    updates = data["updates"][-1]
    return {
        "steps_to_threshold": int(steps[hit]) if hit is not None else None,
        "seconds_to_threshold": wall[hit] if hit is not None else None,
        "final_success_100": final_success,
        "env_steps": int(steps[-1]),
        "wall_seconds": wall[-1],
        "env_steps_per_s": round(steps[-1] / wall[-1], 1),
        "ms_per_update": round(1000 * sum(data["time_update"]) / updates, 2) if updates else None,
        **cost_figures(run, int(steps[hit]) if hit is not None else None),
    }


def cost_figures(run: Path, steps_to_threshold: int | None) -> dict[str, Any]:
    """The run's update cost per env step (from its config.json and env.json) and the update
    TFLOP it spent to the threshold; None where the learner's update is not counted."""
    cost = run_cost(run_config(run), env_report(run))
    if cost is None:
        keys = ("gflop_per_update", "updates_per_env_step", "gflop_per_env_step")
        return dict.fromkeys((*keys, "update_tflop_to_threshold"))
    to_threshold = None
    if steps_to_threshold is not None:
        to_threshold = round(cost.gflop_per_env_step * steps_to_threshold / 1000, 3)
    return {**cost.figures(), "update_tflop_to_threshold": to_threshold}


def run_config(run: Path) -> dict[str, Any]:
    """The run's config.json in the current shape (runs of earlier versions migrate)."""
    return current_shape(json.loads((run / "config.json").read_text()))


def env_report(run: Path) -> dict[str, Any]:
    report: dict[str, Any] = json.loads((run / "env.json").read_text())
    return report


def overrides(run: Path, preset: str) -> list[str]:
    """The run's recipe as `KEY=VALUE` overrides of the preset, read from its config.json, so
    seeds trained by separate invocations are described by what they ran, not by flags."""
    preset_config = with_overrides(TrainConfig().to_dict(), flatten(presets.load(preset)))
    base = flatten(json.loads(preset_config.to_json()))
    ran = flatten(run_config(run))
    keys = sorted(k for k in ran if k not in RUN_KEYS and ran[k] != base.get(k))
    return [f"{k}={json.dumps(ran[k], separators=(',', ':'))}" for k in keys]


def median(values: list[Any]) -> float | None:
    """Median over seeds; a seed that never reached the threshold counts as infinitely late,
    so the median is None when half or more of the seeds missed it."""
    ranked = sorted(float("inf") if v is None else v for v in values)
    mid = statistics.median(ranked) if ranked else None
    return None if mid is None or mid == float("inf") else mid


def finished_seeds(root: Path, name: str) -> list[int]:
    """Seeds of the run directories NAME_sN under `root` that hold a final evaluation."""
    found = []
    for run in root.glob(f"{name}_s*"):
        suffix = run.name[len(name) + 2 :]
        if suffix.isdigit() and (run / "final_eval_100.json").exists():
            found.append(int(suffix))
    return sorted(found)


def seed_entry(run: Path, seed: int, preset: str, threshold: float) -> dict[str, Any]:
    """One seed's summary from the files in its run directory alone. Its
    `steps_to_threshold` is its own first periodic eval at or above the threshold, an eval of
    `eval_episodes` episodes."""
    final_eval = json.loads((run / "final_eval_100.json").read_text())
    entry = {"seed": seed, **seed_figures(run, threshold, final_eval["success_rate"])}
    entry["eval_episodes"] = run_config(run)["eval_episodes"]
    entry["final_eval_episodes"] = final_eval.get("episodes")
    entry["stopped_by_rule"] = bool(final_eval.get("stopped_by_rule", False))
    entry["stop_rule"] = final_eval.get("stop_rule")
    entry["time_limit_s"] = run_config(run)["time_limit_s"]
    entry["overrides"] = overrides(run, preset)
    entry["machine"] = recorded_machine(run)
    return entry


def recorded_seeds(results: Path, task: str) -> dict[int, dict[str, Any]]:
    """The seed entries of an earlier fetch_TASK.json under `results` whose curve CSV lies
    beside it: what is left of seeds whose run directories are gone."""
    path = results / f"fetch_{task}.json"
    if not path.exists():
        return {}
    entries = json.loads(path.read_text()).get("seeds", [])
    return {
        int(e["seed"]): e for e in entries if (results / f"fetch_{task}_s{e['seed']}.csv").exists()
    }


def write_seed_csv(run: Path, path: Path) -> None:
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["env_steps", "wall_seconds", "eval_success_rate"])
        data = read_progress(run / "progress.csv")
        columns = (data["env_steps"], data["wall_seconds"], data["eval_success_rate"])
        for steps, wall, success in zip(*columns, strict=True):
            writer.writerow([int(steps), wall, success])


def shared(entries: list[dict[str, Any]], key: str) -> Any:
    """The seeds' common value of `key`, or "differs between seeds"."""
    values = [e[key] for e in entries]
    return values[0] if all(v == values[0] for v in values) else "differs between seeds"


def run_machine(entries: list[dict[str, Any]], runs: list[Path]) -> dict[str, Any] | str:
    """The machine the seeds trained on, as each run directory recorded it (the load average
    aside); for runs from before that was recorded, this machine, marked so (`runs`: the run
    directories at hand)."""
    recorded = [e["machine"] for e in entries]
    if all(m is None for m in recorded):
        if not runs:
            return "not recorded"
        config = json.loads((runs[0] / "config.json").read_text())
        here = machine(int(config["torch_threads"]), str(config["device"]))
        return {**here, "recorded": "at summary time: these runs did not record their machine"}
    # Compared on the fields every run recorded (older runs lack native_bf16), load aside.
    fields = set.intersection(*(set(m) for m in recorded if m)) - {"load_average_1min", "sittings"}
    steady = [m and {k: m[k] for k in sorted(fields)} for m in recorded]
    if any(m != steady[0] for m in steady):
        return "differs between seeds (see each seed's machine)"
    return {**steady[0], "recorded": "at training"}


def summarize(
    env_id: str,
    preset: str,
    tag: str,
    threshold: float,
    entries: list[dict[str, Any]],
    curves: list[dict[str, list[float]]],
    runs: list[Path],
) -> dict[str, Any]:
    """The JSON of one tag: seeds, medians, and the recipe and machine they share. The cost
    fields are medians too, equal to every seed's unless the recipe differs between seeds.
    `curves` are the seeds' periodic evals (columns env_steps, wall_seconds,
    eval_success_rate), in the order of `entries`; `runs` the run directories at hand."""

    def med(key: str) -> float | None:
        return median([e[key] for e in entries])

    return {
        "env": env_id,
        "preset": preset,
        "tag": tag,
        "overrides": shared(entries, "overrides"),
        "threshold": threshold,
        "stop_rule": shared(entries, "stop_rule"),
        "final_eval_episodes": shared(entries, "final_eval_episodes"),
        "machine": run_machine(entries, runs),
        "recipe_differs_between_seeds": any(
            e["overrides"] != entries[0]["overrides"] for e in entries
        ),
        "gflop_per_update": med("gflop_per_update"),
        "updates_per_env_step": med("updates_per_env_step"),
        "gflop_per_env_step": med("gflop_per_env_step"),
        "seeds": entries,
        "median_steps_to_threshold": med("steps_to_threshold"),
        "median_seconds_to_threshold": med("seconds_to_threshold"),
        "median_update_tflop_to_threshold": med("update_tflop_to_threshold"),
        "median_final_success_100": statistics.median(e["final_success_100"] for e in entries),
        "over_seeds": over_seeds(curves, entries, threshold),
    }


def mean_and_ci(scores: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per column of a [seeds, points] matrix: the mean over seeds and its 95% bootstrap CI
    [2, points] (seeds resampled with replacement; rliable where installed)."""
    estimates = stats.interval_estimates({"s": scores}, lambda m: m.mean(axis=0), reps=2000)
    points, cis = estimates["s"]
    return points, cis


def eval_matrix(curves: list[dict[str, list[float]]]) -> tuple[list[int], np.ndarray, np.ndarray]:
    """(the eval steps every seed reached, their success [seeds, steps], the wall seconds at
    them [seeds, steps])."""
    common = sorted(set.intersection(*({int(x) for x in c["env_steps"]} for c in curves)))
    success, wall = [], []
    for c in curves:
        at = {int(x): i for i, x in enumerate(c["env_steps"])}
        success.append([c["eval_success_rate"][at[x]] for x in common])
        wall.append([c["wall_seconds"][at[x]] for x in common])
    return common, np.array(success, float), np.array(wall, float)


def over_seeds(
    curves: list[dict[str, list[float]]], entries: list[dict[str, Any]], threshold: float
) -> dict[str, Any]:
    """The protocol's figures over the seeds: per eval step the mean success and its 95%
    bootstrap CI; the first step where that mean reaches `threshold`, with its update TFLOP and
    the seeds' mean wall seconds there; the final 100-episode mean and its CI."""
    steps, success, wall = eval_matrix(curves)
    mean, ci = mean_and_ci(success)
    hit = next((i for i, m in enumerate(mean) if m >= threshold - EPS), None)
    final = np.array([[e["final_success_100"]] for e in entries], float)
    final_mean, final_ci = mean_and_ci(final)
    gflop = median([e["gflop_per_env_step"] for e in entries])
    to_hit = steps[hit] if hit is not None else None
    return {
        "seeds": [e["seed"] for e in entries],
        "eval_episodes": shared(entries, "eval_episodes"),
        "bootstrap": f"95% percentile CI of the mean over seeds, 2000 resamples ({stats.BACKEND})",
        "steps_to_threshold": to_hit,
        "seconds_to_threshold": round(float(wall[:, hit].mean()), 1) if hit is not None else None,
        "update_tflop_to_threshold": (
            round(gflop * to_hit / 1000, 3) if gflop is not None and to_hit else None
        ),
        "seeds_steps_to_threshold": [e["steps_to_threshold"] for e in entries],
        "final_success_100": {
            "mean": round(float(final_mean[0]), 4),
            "ci": [round(float(final_ci[0, 0]), 4), round(float(final_ci[1, 0]), 4)],
            "seeds": [e["final_success_100"] for e in entries],
        },
        "wall_seconds": [e["wall_seconds"] for e in entries],
        "curve": [
            {
                "env_steps": x,
                "mean": round(float(m), 4),
                "ci": [round(float(lo), 4), round(float(hi), 4)],
            }
            for x, m, lo, hi in zip(steps, mean, ci[0], ci[1], strict=True)
        ],
    }


def plot_seeds(curves: list[dict[str, list[float]]], out: Path, title: str) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, x in zip(axes, ("env_steps", "wall_seconds"), strict=True):
        grid = np.unique(np.concatenate([c[x] for c in curves]))
        # A seed that ended early is held at its last value, so the band stays defined.
        ys = np.stack([np.interp(grid, c[x], c["eval_success_rate"]) for c in curves])
        mean, ci = mean_and_ci(ys)
        ax.plot(grid, mean, label=f"mean of {len(curves)} seed(s)")
        ax.fill_between(grid, ci[0], ci[1], alpha=0.25, label="95% bootstrap CI")
        ax.set_xlabel(x.replace("_", " "))
        ax.set_ylabel("periodic eval success")
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)

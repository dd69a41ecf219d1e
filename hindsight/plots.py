"""Learning-curve plots from progress.csv files."""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def read_progress(path: str | Path) -> dict[str, list[float]]:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return {}
    return {key: [float(r[key]) for r in rows if r[key] != ""] for key in rows[0]}


def plot_learning_curve(progress_csv: str | Path, out_png: str | Path, title: str = "") -> Path:
    data = read_progress(progress_csv)
    fig, ax = plt.subplots(figsize=(6, 4))
    if data:
        ax.plot(data["env_steps"], data["eval_success_rate"], marker="o", ms=3)
    ax.set_xlabel("env steps")
    ax.set_ylabel("eval success rate")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(out_png, dpi=100)
    plt.close(fig)
    return Path(out_png)


def _run_label(config: dict, differing: list[str]) -> str:
    parts = [f"{k}={_lookup(config, k)}" for k in differing]
    return ", ".join(parts) or f"{config.get('env_id')} {config.get('algo')}"


def _lookup(config: dict, dotted: str) -> object:
    node: object = config
    for part in dotted.split("."):
        node = node.get(part) if isinstance(node, dict) else None
    return node


def _flat_keys(config: dict, prefix: str = "") -> dict[str, object]:
    flat: dict[str, object] = {}
    for key, value in config.items():
        if isinstance(value, dict) and key != "env_kwargs":
            flat.update(_flat_keys(value, f"{prefix}{key}."))
        else:
            flat[prefix + key] = json.dumps(value, sort_keys=True)
    return flat


def group_runs(run_dirs: Sequence[str | Path]) -> dict[str, list[Path]]:
    """Runs whose configs differ only in seed and out are seeds of one config: one group."""
    configs = {Path(d): json.loads((Path(d) / "config.json").read_text()) for d in run_dirs}
    ignored = {"seed", "out", "time_limit_s", "progress", "tensorboard"}
    flat = {
        d: {k: v for k, v in _flat_keys(c).items() if k not in ignored} for d, c in configs.items()
    }
    keys = sorted(set().union(*flat.values()))
    differing = [k for k in keys if len({f.get(k) for f in flat.values()}) > 1]
    groups: dict[str, list[Path]] = {}
    for d, c in configs.items():
        groups.setdefault(_run_label(c, differing), []).append(d)
    return groups


def plot_runs(run_dirs: Sequence[str | Path], out_png: str | Path, x: str = "env_steps") -> Path:
    """Overlay runs; each group of seeds is drawn as its mean with a +-1 std band."""
    for d in run_dirs:
        if not (Path(d) / "progress.csv").exists():
            raise ValueError(f"{d} has no progress.csv: is it a hindsight run directory?")
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for label, dirs in group_runs(run_dirs).items():
        curves = [read_progress(Path(d) / "progress.csv") for d in dirs]
        curves = [c for c in curves if c]
        if not curves:
            continue
        grid = np.unique(np.concatenate([c[x] for c in curves]))
        # Each seed is held at its last value past its end, so bands stay defined.
        ys = np.stack([np.interp(grid, c[x], c["eval_success_rate"]) for c in curves])
        mean, std = ys.mean(0), ys.std(0)
        (line,) = ax.plot(grid, mean, label=f"{label} (n={len(curves)})")
        if len(curves) > 1:
            ax.fill_between(grid, mean - std, mean + std, color=line.get_color(), alpha=0.2)
    ax.set_xlabel(x.replace("_", " "))
    ax.set_ylabel("eval success rate")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out_png, dpi=100)
    plt.close(fig)
    return Path(out_png)

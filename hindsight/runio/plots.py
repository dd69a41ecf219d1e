"""Learning-curve plots from progress.csv files."""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hindsight.runio.rundir import atomic_output  # noqa: E402

if TYPE_CHECKING:
    from hindsight.config import TrainConfig

FEW_POINTS = 20
"""Curves with at most this many points are drawn with markers, so one point still shows."""
NEEDED = ("env_steps", "wall_seconds", "eval_success_rate")


class PlotError(ValueError):
    """A run directory cannot be plotted; the message names the file and the fix."""


def read_progress(path: str | Path) -> dict[str, list[float]]:
    """Columns of a progress.csv as floats; {} for a file without rows."""
    try:
        with open(path, newline="") as f:
            # A row cut short (a run killed mid-write) has None for its missing values.
            rows = [r for r in csv.DictReader(f) if None not in r.values()]
    except (UnicodeDecodeError, csv.Error) as exc:
        raise PlotError(f"{path} is not a CSV file ({exc}); {_RETRAIN}") from None
    if not rows:
        return {}
    data: dict[str, list[float]] = {}
    for key in rows[0]:
        if key is None:
            raise PlotError(f"{path} has rows with more values than columns; {_RETRAIN}")
        try:
            data[key] = [float(r[key]) for r in rows if r[key] not in ("", None)]
        except ValueError:
            bad = next(r[key] for r in rows if not _is_number(r[key]))
            raise PlotError(
                f"{path} has a non-number {bad!r} in column {key!r}; fix or delete that row"
            ) from None
    return data


def read_curves(path: Path, x: str) -> dict[str, list[float]]:
    """A progress.csv that can be plotted against `x`: its columns, rows and numbers."""
    if not path.exists():
        raise PlotError(f"{path.parent} has no progress.csv: is it a hindsight run directory?")
    data = read_progress(path)
    if not data:
        raise PlotError(f"{path} holds no rows yet; plot it after the first epoch has ended")
    missing = [k for k in (*NEEDED, x) if k not in data]
    if missing:
        raise PlotError(
            f"{path} lacks the column(s) {', '.join(dict.fromkeys(missing))}; it is not a "
            f"hindsight progress.csv ({_RETRAIN})"
        )
    if len(data[x]) != len(data["eval_success_rate"]):
        raise PlotError(f"{path} has rows with empty {x} or eval_success_rate; {_RETRAIN}")
    return data


_RETRAIN = "give the directory of a hindsight run, or rerun its training"


def _is_number(value: str | None) -> bool:
    try:
        float(value or "")
    except ValueError:
        return False
    return True


def _marker(points: int) -> dict[str, Any]:
    return {"marker": "o", "ms": 3} if points <= FEW_POINTS else {}


def run_title(config: TrainConfig) -> str:
    """The learning curve's title: the learner, with HER and its strategy where the replay
    relabels (not PPO, which learns from its own episodes; under coop, DDPG's replay does)."""
    her = f"+HER({config.her.strategy})" if config.her.relabel_prob > 0 else ""
    learner = {"ppo": "ppo", "coop": f"coop (PPO + DDPG{her})"}.get(config.algo)
    return f"{config.env_id} {learner or config.algo + her}"


def plot_learning_curve(progress_csv: str | Path, out_png: str | Path, title: str = "") -> Path:
    data = read_progress(progress_csv)
    fig, ax = plt.subplots(figsize=(6, 4))
    if data:
        ax.plot(data["env_steps"], data["eval_success_rate"], **_marker(len(data["env_steps"])))
    ax.set_xlabel("env steps")
    ax.set_ylabel("eval success rate")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.set_title(title)
    fig.tight_layout()
    with atomic_output(out_png) as tmp:
        fig.savefig(tmp, dpi=100)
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
    configs = {Path(d): read_config(Path(d)) for d in run_dirs}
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


def read_config(run_dir: Path) -> dict:
    path = run_dir / "config.json"
    if not path.exists():
        raise PlotError(f"{run_dir} has no config.json: is it a hindsight run directory?")
    try:
        config = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise PlotError(f"{path} is not valid JSON ({exc}); restore it or rerun training") from None
    if not isinstance(config, dict):
        raise PlotError(
            f"{path} holds a JSON {type(config).__name__}, not a config object; restore it or "
            "rerun training"
        )
    return config


def plot_runs(run_dirs: Sequence[str | Path], out_png: str | Path, x: str = "env_steps") -> Path:
    """Overlay runs; each group of seeds is drawn as its mean with a +-1 std band."""
    for d in run_dirs:
        if not Path(d).is_dir():
            raise PlotError(f"{d} is not a directory; give hindsight run directories")
    curves_of = {Path(d): read_curves(Path(d) / "progress.csv", x) for d in run_dirs}
    groups = group_runs(run_dirs)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for label, dirs in groups.items():
        curves = [curves_of[Path(d)] for d in dirs]
        grid = np.unique(np.concatenate([c[x] for c in curves]))
        # Each seed is held at its last value past its end, so bands stay defined.
        ys = np.stack([np.interp(grid, c[x], c["eval_success_rate"]) for c in curves])
        mean, std = ys.mean(0), ys.std(0)
        (line,) = ax.plot(grid, mean, label=f"{label} (n={len(curves)})", **_marker(len(grid)))
        if len(curves) > 1:
            ax.fill_between(grid, mean - std, mean + std, color=line.get_color(), alpha=0.2)
    ax.set_xlabel(x.replace("_", " "))
    ax.set_ylabel("eval success rate")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    out = output_path(out_png, "curves.png")
    with atomic_output(out) as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)
    return out


def output_path(output: str | Path, default_name: str) -> Path:
    """Where `-o OUTPUT` writes: into OUTPUT when it is a folder (or ends in a slash), with
    the default suffix when it has none (as matplotlib would add it), else OUTPUT itself."""
    path = Path(output)
    if path.is_dir() or str(output).endswith(os.sep):
        return path / default_name
    return path if path.suffix else path.with_name(path.name + Path(default_name).suffix)

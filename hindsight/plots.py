"""Learning-curve plots from progress.csv files."""

from __future__ import annotations

import csv
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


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

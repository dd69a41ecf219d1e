"""PNGs of a figure: mean eval success with pointwise 95% bootstrap CI bands (against env steps
or wall seconds), and the performance profile of final success (rliable's run-score
distribution: the fraction of runs whose score, as the summary's, is above each threshold tau)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from benchmarks.her_paper import stats

if TYPE_CHECKING:
    from benchmarks.her_paper.report import Curve

GRID = 50
"""Points of the common wall-seconds grid the runs of one method are interpolated onto."""


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def aligned(curves: list[Curve], x: str) -> tuple[np.ndarray, np.ndarray]:
    """(x [P], success [runs, P]) of one method's runs on a shared x-axis: env steps cut to
    the shortest run; wall seconds interpolated onto a grid up to the shortest run's end."""
    if x == "env_steps":
        n = min(len(c.success) for c in curves)
        return curves[0].env_steps[:n], np.stack([c.success[:n] for c in curves])
    end = min(float(c.wall_seconds[-1]) for c in curves)
    grid = np.linspace(min(float(c.wall_seconds[0]) for c in curves), end, GRID)
    return grid, np.stack([np.interp(grid, c.wall_seconds, c.success) for c in curves])


def curves(
    figure: str,
    title: str,
    by: dict[tuple[str, str], list[Curve]],
    x: str,
    out: Path,
    reps: int,
) -> Path:
    """One panel per task, one mean curve with its CI band per variant."""
    plt = _pyplot()
    envs = list(dict.fromkeys(env for env, _ in by))
    fig, axes = plt.subplots(1, len(envs), figsize=(5.5 * len(envs), 4), squeeze=False)
    for ax, env in zip(axes[0], envs, strict=True):
        for (e, name), members in by.items():
            if e != env:
                continue
            xs, success = aligned(members, x)
            # Each eval point is its own stratum: a pointwise band, as rliable's curves.
            ((points, cis),) = stats.interval_estimates(
                {name: success}, lambda s: s.mean(0), reps
            ).values()
            style = "--" if name.startswith("ddpg") or name == "none" else "-"
            ax.plot(xs, points, style, label=f"{name} ({len(members)} runs)")
            ax.fill_between(xs, cis[0], cis[1], alpha=0.2)
        ax.set_title(env)
        ax.set_xlabel(
            "env steps" if x == "env_steps" else "wall seconds (contended 2-core machine)"
        )
        if x == "env_steps":  # 100k, not 100000: six-digit ticks run into each other
            ax.xaxis.set_major_formatter(lambda v, _: f"{v / 1000:.0f}k")
        ax.set_ylabel("eval success rate (mean, 95% CI)")
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    path = out / f"{figure}_{'steps' if x == 'env_steps' else 'wall'}.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def profile(figure: str, title: str, scores: dict[str, np.ndarray], out: Path, reps: int) -> Path:
    """Fraction of runs whose score ([runs, 1] per method, label env|variant: the summary's
    score, final 100-episode success or last eval) is > tau, with CIs."""
    plt = _pyplot()
    taus = np.linspace(0.0, 1.0, 41)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for name, (points, cis) in stats.performance_profile(scores, taus, reps).items():
        ax.plot(taus, points, label=name.replace("|", " "))
        ax.fill_between(taus, cis[0], cis[1], alpha=0.15)
    ax.set_xlabel("final success threshold tau (the summary's score of each method)")
    ax.set_ylabel("fraction of runs with success > tau")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(f"{title}: performance profile")
    fig.tight_layout()
    path = out / f"{figure}_profile.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path

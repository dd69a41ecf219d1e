"""From the per-run CSVs of a figure to its summary JSON (statistics, verdicts, budgets) and
PNGs (mean curves with 95% CI bands against env steps and wall seconds, performance profile)."""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from benchmarks.her_paper import stats
from benchmarks.her_paper.runner import Run


@dataclass(frozen=True)
class Claim:
    """The paper's claim that `better` ends with a higher success than `worse` on `env`."""

    env: str
    better: str
    worse: str


@dataclass(frozen=True)
class Finding:
    name: str
    paper: str
    """The claim in the paper's words (section and figure)."""
    claims: tuple[Claim, ...]


@dataclass(frozen=True)
class Curve:
    """One run's eval curve."""

    env_steps: np.ndarray
    wall_seconds: np.ndarray
    success: np.ndarray


def read_curve(path: Path) -> Curve:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise SystemExit(f"{path} has no rows; delete it and its .done.json to redo the run")
    cols = {k: np.array([float(r[k]) for r in rows]) for k in ("env_steps", "wall_seconds")}
    return Curve(
        cols["env_steps"],
        cols["wall_seconds"],
        np.array([float(r["eval_success_rate"]) for r in rows]),
    )


def load(runs: Sequence[Run]) -> dict[tuple[str, str], list[Curve]]:
    """Curves by (env, variant) of the runs that have finished (a marker and a CSV)."""
    out: dict[tuple[str, str], list[Curve]] = {}
    for run in runs:
        if run.marker.exists() and run.csv.exists():
            out.setdefault((run.env, run.variant), []).append(read_curve(run.csv))
    return out


def summary(
    figure: str,
    title: str,
    runs: Sequence[Run],
    findings: Sequence[Finding],
    full_steps: dict[str, int],
    reps: int = 2000,
) -> dict[str, object]:
    """The summary JSON: per (env, variant) the final success of each run with IQM and mean
    and their CIs; per finding its claims' verdicts and, if inconclusive, the budget needed."""
    curves = load(runs)
    scores = {f"{e}|{v}": np.array([[c.success[-1]] for c in cs]) for (e, v), cs in curves.items()}
    est = stats.final_estimates(scores, reps) if scores else {}
    methods = []
    for (env, variant), cs in curves.items():
        e = est[f"{env}|{variant}"]
        walls = [float(c.wall_seconds[-1]) for c in cs]
        methods.append(
            {
                "env": env,
                "variant": variant,
                "runs": len(cs),
                "env_steps": int(min(c.env_steps[-1] for c in cs)),
                "final_success": [round(float(c.success[-1]), 3) for c in cs],
                "iqm": e["iqm"].as_dict(),
                "mean": e["mean"].as_dict(),
                "wall_seconds_mean": round(float(np.mean(walls)), 1),
                "env_steps_per_s": round(
                    float(np.mean([c.env_steps[-1] / max(c.wall_seconds[-1], 1e-9) for c in cs])), 1
                ),
            }
        )
    judged = [judge(f, est, curves, full_steps) for f in findings]
    return {
        "figure": figure,
        "title": title,
        "statistic": "final eval success (deterministic policy, success at the last step); "
        f"IQM and mean over runs; stratified bootstrap 95% percentile CIs, {reps} resamples",
        "backend": stats.BACKEND,
        "rule": "claim A > B: confirmed if IQM CI of A lies above B's, refuted if below, "
        "inconclusive if they overlap; a finding: refuted if any claim is, confirmed if all are",
        "planned_runs": len(runs),
        "finished_runs": sum(len(cs) for cs in curves.values()),
        "methods": methods,
        "findings": judged,
    }


def judge(
    finding: Finding,
    est: dict[str, dict[str, stats.Estimate]],
    curves: dict[tuple[str, str], list[Curve]],
    full_steps: dict[str, int],
) -> dict[str, object]:
    """One finding's claims, judged on the IQM; claims whose methods did not run are listed."""
    judged, missing, needs = [], [], []
    for c in finding.claims:
        a, b = est.get(f"{c.env}|{c.better}"), est.get(f"{c.env}|{c.worse}")
        if a is None or b is None:
            missing.append(asdict(c))
            continue
        v = stats.verdict(a["iqm"], b["iqm"])
        row: dict[str, object] = {**asdict(c), "verdict": v}
        row["gap"] = round(a["iqm"].point - b["iqm"].point, 4)
        if v == "inconclusive":
            seeds = min(len(curves[(c.env, c.better)]), len(curves[(c.env, c.worse)]))
            steps = int(min(x.env_steps[-1] for x in curves[(c.env, c.better)]))
            need = stats.needed_budget(a["iqm"], b["iqm"], seeds, steps, full_steps[c.env])
            row["needed"] = asdict(need)
            needs.append(need)
        judged.append(row)
    out: dict[str, object] = {"name": finding.name, "paper": finding.paper}
    out["verdict"] = stats.combine([r["verdict"] for r in judged]) if judged else "not run"  # type: ignore[misc]
    if needs:
        out["needed"] = {
            "env_steps": max(n.env_steps for n in needs),
            "seeds": max(n.seeds for n in needs),
        }
    out["claims"] = judged
    out["not_run"] = missing
    return out


def write(
    figure: str, data: dict[str, object], runs: Sequence[Run], out: Path, reps: int
) -> list[Path]:
    """<figure>_summary.json and the PNGs; returns their paths."""
    from benchmarks.her_paper import plots

    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{figure}_summary.json"
    path.write_text(json.dumps(data, indent=1) + "\n")
    curves = load(runs)
    if not curves:
        return [path]
    pngs = [
        plots.curves(figure, str(data["title"]), curves, x, out, reps)
        for x in ("env_steps", "wall_seconds")
    ]
    return [path, *pngs, plots.profile(figure, str(data["title"]), curves, out, reps)]


def print_summary(data: dict[str, object]) -> None:
    for m in data["methods"]:  # type: ignore[attr-defined]
        iqm, mean = m["iqm"], m["mean"]
        print(
            f"{m['env']:22s} {m['variant']:16s} IQM {iqm['point']:.2f} [{iqm['lo']:.2f}, "
            f"{iqm['hi']:.2f}]  mean {mean['point']:.2f} [{mean['lo']:.2f}, {mean['hi']:.2f}]"
            f"  {m['runs']} runs, {m['env_steps']} steps, {m['env_steps_per_s']} steps/s"
        )
    for f in data["findings"]:  # type: ignore[attr-defined]
        need = f.get("needed")
        tail = f" (needs ~{need['env_steps']} steps x {need['seeds']} seeds)" if need else ""
        print(f"{f['name']}: {f['verdict']}{tail}")

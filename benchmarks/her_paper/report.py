"""From the per-run CSVs and markers of a figure to its summary JSON (statistics, verdicts,
budgets, steps to 0.9, core-hours) and PNGs (mean curves with 95% CI bands against env steps
and wall seconds, performance profile).

A method's score is each run's `final_success_100` (its final policy on 100 fresh episodes,
`markers.score`) when every finished run of the method has one, else each run's last periodic
eval (10 episodes); `score` in the method's entry says which, and the claims name both sides'.
A claim of learning speed (`Claim.measure == "auc"`) compares instead each run's mean periodic
eval success over the whole run, the area under its learning curve: where both methods end at
the ceiling, as the extensions on FetchPush do at twice the recipe's steps to 0.9, the final
score cannot tell them apart but the curve can.
"""

from __future__ import annotations

import csv
import functools
import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np

from benchmarks.common import known_train_config
from benchmarks.her_paper import markers, runner, stats
from benchmarks.her_paper.runner import Run

THRESHOLD = 0.9
"""Steps to THRESHOLD: the env steps of a run's first periodic eval at or above it."""
LAST_EVAL = "last_eval"
"""The score of a method some of whose runs lack final_success_100: each run's last eval."""
AUC: Literal["auc"] = "auc"
"""The score of a learning-speed claim: each run's mean periodic eval success over the run."""
Measure = Literal["final", "auc"]


@dataclass(frozen=True)
class Claim:
    """The claim that `better` ends with a higher success than `worse` on `env` (measure
    "final"), or learns faster: a higher mean eval success over the run (measure "auc")."""

    env: str
    better: str
    worse: str
    measure: Measure = "final"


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
    marker: dict[str, Any] = field(default_factory=dict)
    """The run's completion marker (empty when read from a CSV alone)."""

    @property
    def steps_to_threshold(self) -> int | None:
        hits = np.flatnonzero(self.success >= THRESHOLD)
        return int(self.env_steps[hits[0]]) if hits.size else None

    @property
    def auc(self) -> float:
        """Mean periodic eval success over the run: evals are equally spaced in env steps, so
        this is the area under the learning curve over the budget, scaled to [0, 1]."""
        return float(self.success.mean())

    @property
    def cores(self) -> int:
        """Cores the run kept busy (`runner.cores`: processes x torch threads), at most the CPUs
        of the machine it ran on (the marker's `cpus`; 8 ranks on 2 cores use 2)."""
        n = runner.cores(self.marker.get("args") or [])
        return min(n, int(self.marker["cpus"])) if self.marker.get("cpus") else n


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
    """Curves (with their markers) by (env, variant) of the finished runs (marker and CSV)."""
    out: dict[tuple[str, str], list[Curve]] = {}
    for run in runs:
        if run.marker.exists() and run.csv.exists():
            curve = replace(read_curve(run.csv), marker=markers.read(run.marker))
            out.setdefault((run.env, run.variant), []).append(curve)
    return out


def score_name(curves: Sequence[Curve]) -> str:
    """The score of a method: final_success_100 if every run has it, else last_eval."""
    return markers.SCORE if all(markers.SCORE in c.marker for c in curves) else LAST_EVAL


def scores(curves: Sequence[Curve]) -> list[float]:
    """Each run's score by `score_name`."""
    if score_name(curves) == markers.SCORE:
        return [float(c.marker[markers.SCORE]) for c in curves]
    return [float(c.success[-1]) for c in curves]


@functools.cache
def _eval_episodes(args: tuple[str, ...]) -> int:
    config = known_train_config(args)  # None: arguments this version no longer reads
    return 0 if config is None else int(config.eval_episodes)


def eval_episodes(curve: Curve) -> int:
    """Episodes of one of the run's periodic evals, as its marker's arguments resolve them
    (preset, flags, --set); 0 when unknown (no marker, or arguments this version refuses)."""
    args = curve.marker.get("args")
    return _eval_episodes(tuple(args)) if args else 0


def trials(curves: Sequence[Curve], measure: Measure = "final") -> list[int]:
    """The eval episodes behind each run's score (`stats.interval_estimates`' two-level
    bootstrap): final_success_100's own episodes, one periodic eval's for last_eval, and all of
    the run's periodic evals for auc (the mean of unequal success rates varies less than one
    binomial of the same mean: the CI errs wide)."""
    if measure == AUC:
        return [eval_episodes(c) * c.success.size for c in curves]
    if score_name(curves) == markers.SCORE:
        return [int(c.marker.get("final_eval_episodes", markers.EPISODES)) for c in curves]
    return [eval_episodes(c) for c in curves]


def median_steps(steps: Sequence[int | None]) -> float | None:
    """Median steps to THRESHOLD, a run that never got there counted as infinitely slow;
    None when the median is such a run."""
    med = float(np.median([math.inf if s is None else s for s in steps]))
    return None if math.isinf(med) else med


def core_hours(curves: Sequence[Curve]) -> float:
    """Training wall seconds x cores used / 3600 (`Curve.cores`)."""
    return sum(float(c.wall_seconds[-1]) * c.cores for c in curves) / 3600


def update_tflop(curves: Sequence[Curve]) -> float | None:
    """Update TFLOP the runs spent: each run's GFLOP per env step (`benchmarks.flops`, from its
    marker's arguments) times its env steps; None when a run's cost cannot be counted."""
    from benchmarks.flops import args_cost

    costs = [args_cost(tuple(c.marker.get("args") or ())) for c in curves]
    known = [cost.gflop_per_env_step for cost in costs if cost is not None]
    if len(known) < len(curves):
        return None
    return round(
        sum(g * float(c.env_steps[-1]) for g, c in zip(known, curves, strict=True)) / 1000, 1
    )


def summary(
    figure: str,
    title: str,
    runs: Sequence[Run],
    findings: Sequence[Finding],
    full_steps: dict[str, int],
    reps: int = 2000,
) -> dict[str, Any]:
    """The summary JSON: per (env, variant) each run's score with IQM and mean and their CIs,
    steps to 0.9 and core-hours; per finding its claims' verdicts and, if inconclusive, the
    budget needed; the figure's recipe and core-hours."""
    curves = load(runs)
    keys = {f"{e}|{v}": cs for (e, v), cs in curves.items()}
    by_method = {k: np.array(scores(cs))[:, None] for k, cs in keys.items()}
    n_final = {k: np.array(trials(cs))[:, None] for k, cs in keys.items()}
    est = stats.final_estimates(by_method, reps, trials=n_final) if by_method else {}
    aucs = {k: np.array([c.auc for c in cs])[:, None] for k, cs in keys.items()}
    n_auc = {k: np.array(trials(cs, AUC))[:, None] for k, cs in keys.items()}
    est_auc = stats.final_estimates(aucs, reps, trials=n_auc) if aucs else {}
    methods = [
        method(env, variant, cs, est[key], est_auc[key])
        for (env, variant), cs in curves.items()
        for key in [f"{env}|{variant}"]
    ]
    planned: dict[tuple[str, str], int] = {}
    for r in runs:
        planned[(r.env, r.variant)] = planned.get((r.env, r.variant), 0) + 1
    judged = [judge(f, est, curves, full_steps, planned, est_auc) for f in findings]
    everything = [c for cs in curves.values() for c in cs]
    shared = [c for c in everything if "shared_from" in c.marker]
    return {
        "figure": figure,
        "title": title,
        "recipe": sorted({_preset(r.args) for r in runs}),
        "budgets": {r.env: r.total_steps for r in runs},
        "statistic": f"per method `score`: {markers.SCORE} = success of the final policy on "
        f"{markers.EPISODES} fresh episodes (hindsight eval, seed {markers.EVAL_SEED}) when every "
        f"run of the method has it, else {LAST_EVAL} = the last periodic eval (deterministic "
        "policy, success at the last step, eval_episodes episodes); IQM and mean over runs; "
        f"two-level stratified bootstrap 95% percentile CIs, {reps} resamples: runs with "
        "replacement, then each drawn run's score as Binomial(its eval episodes, score) / "
        "episodes, so a CI holds each run's eval noise as well as the spread of the runs",
        "backend": "numpy",
        "curves_backend": stats.BACKEND,
        "rule": "claim A > B, once every planned run of A and B has finished: confirmed if IQM "
        "CI of A lies above B's, refuted if below, inconclusive if they overlap (before that: "
        "inconclusive, with the runs still missing); a finding: refuted if any claim is, "
        "confirmed if all are. A learning-speed claim (measure auc) applies the rule to each "
        "run's mean periodic eval success over the run instead of its score",
        "threshold": THRESHOLD,
        "planned_runs": len(runs),
        "finished_runs": len(everything),
        "shared_runs": len(shared),
        "core_hours": round(core_hours(everything), 2),
        "core_hours_shared": round(core_hours(shared), 2),
        "core_hours_note": "training wall seconds x cores used / 3600 of the finished runs (one "
        "process with torch_threads=1 per run counts 1; a run of N workers with T threads "
        "each counts N x T, at most the machine's CPUs); "
        "core_hours_shared is the part trained by another figure (shared_from)",
        "update_tflop": update_tflop(everything),
        "update_tflop_shared": update_tflop(shared),
        "update_tflop_note": "learner-update TFLOP of the finished runs, machine-free: each "
        "run's update GFLOP per env step (benchmarks.flops, from its marker's arguments) times "
        "its env steps; null when a run's cost cannot be counted",
        "methods": methods,
        "findings": judged,
    }


def method(
    env: str,
    variant: str,
    cs: Sequence[Curve],
    est: dict[str, stats.Estimate],
    est_auc: dict[str, stats.Estimate],
) -> dict[str, Any]:
    """One method's entry of the summary."""
    steps = [c.steps_to_threshold for c in cs]
    walls = [float(c.wall_seconds[-1]) for c in cs]
    final_100 = [c.marker.get(markers.SCORE) for c in cs]
    return {
        "env": env,
        "variant": variant,
        "runs": len(cs),
        "env_steps": int(min(c.env_steps[-1] for c in cs)),
        "score": score_name(cs),
        "final_success": [round(float(c.success[-1]), 3) for c in cs],
        markers.SCORE: final_100 if any(v is not None for v in final_100) else None,
        "iqm": est["iqm"].as_dict(),
        "mean": est["mean"].as_dict(),
        AUC: {
            "runs": [round(c.auc, 4) for c in cs],
            "iqm": est_auc["iqm"].as_dict(),
            "mean": est_auc["mean"].as_dict(),
        },
        f"steps_to_{THRESHOLD}": steps,
        f"steps_to_{THRESHOLD}_median": median_steps(steps),
        "shared_from": [c.marker.get("shared_from") for c in cs],
        "core_hours": round(core_hours(cs), 2),
        "update_tflop": update_tflop(cs),
        "wall_seconds_mean": round(float(np.mean(walls)), 1),
        "env_steps_per_s": round(
            float(np.mean([c.env_steps[-1] / max(c.wall_seconds[-1], 1e-9) for c in cs])), 1
        ),
    }


def _preset(args: Sequence[str]) -> str:
    return args[args.index("--preset") + 1] if "--preset" in args else "(no preset)"


def judge(
    finding: Finding,
    est: dict[str, dict[str, stats.Estimate]],
    curves: dict[tuple[str, str], list[Curve]],
    full_steps: dict[str, int],
    planned: dict[tuple[str, str], int] | None = None,
    est_auc: dict[str, dict[str, stats.Estimate]] | None = None,
) -> dict[str, Any]:
    """One finding's claims, judged on the IQM (of the score, or for a learning-speed claim of
    the mean eval over the run); claims whose methods did not run are listed. A claim is
    judged only once both sides have all their `planned` runs: with fewer, CIs over one or two
    points can look separated by chance, so it stays inconclusive."""
    judged, missing, needs = [], [], []
    for c in finding.claims:
        table = (est_auc or {}) if c.measure == AUC else est
        a, b = table.get(f"{c.env}|{c.better}"), table.get(f"{c.env}|{c.worse}")
        if a is None or b is None:
            missing.append(asdict(c))
            continue
        row: dict[str, Any] = {**asdict(c), "verdict": stats.verdict(a["iqm"], b["iqm"])}
        row["scores"] = _claim_scores(c, curves)
        row["gap"] = gap = round(a["iqm"].point - b["iqm"].point, 4)
        need = _explain(row, c, gap, a["iqm"], b["iqm"], curves, full_steps, planned or {})
        if need is not None:
            needs.append(need)
        judged.append(row)
    out: dict[str, Any] = {"name": finding.name, "paper": finding.paper}
    out["verdict"] = stats.combine([r["verdict"] for r in judged]) if judged else "not run"
    confirmed = sum(r["verdict"] == "confirmed" for r in judged)
    waiting = [m for m in missing if planned is None or _planned(m, planned)]
    outside = len(missing) - len(waiting)
    if waiting and judged:
        out["partial"] = (
            f"{confirmed} of {len(finding.claims)} claims confirmed, {len(missing)} not run yet"
        )
        if out["verdict"] == "confirmed":  # confirmed only by all of its planned claims
            out["verdict"] = "inconclusive"
    elif outside and judged:  # the reduced matrix leaves them out: its verdict is on the rest
        out["partial"] = (
            f"on the {len(judged)} planned of {len(finding.claims)} claims "
            f"({outside} outside the planned matrix)"
        )
    if needs:
        out["needed"] = {
            "env_steps": max(n.env_steps for n in needs),
            "seeds": max(n.seeds for n in needs),
        }
    out["claims"] = judged
    out["not_run"] = missing
    return out


def _explain(
    row: dict[str, Any],
    c: Claim,
    gap: float,
    better: stats.Estimate,
    worse: stats.Estimate,
    curves: dict[tuple[str, str], list[Curve]],
    full_steps: dict[str, int],
    planned: dict[tuple[str, str], int],
) -> stats.Needed | None:
    """Say in `row` why a claim is not settled, and return the budget that would settle it
    when more seeds or steps could. A claim missing some of its planned runs is inconclusive
    whatever its CIs. A gap under MIN_GAP needs nothing more once it is the same speed, or
    once every run had the full budget: asking for the budget they already had says nothing."""
    have = {x: len(curves[(c.env, x)]) for x in (c.better, c.worse)}
    want = {x: planned.get((c.env, x), 0) for x in (c.better, c.worse)}
    if any(have[x] < want[x] for x in have):
        row["verdict"] = "inconclusive"
        row["incomplete"] = ", ".join(f"{x}: {have[x]} of {want[x]} runs" for x in have)
        return None
    if row["verdict"] != "inconclusive":
        return None
    small = abs(gap) < stats.MIN_GAP
    if small and c.measure == AUC:
        row["note"] = f"no gap (under {stats.MIN_GAP}): the same speed within this budget"
        return None
    if small and _ran_full(c, curves, full_steps):
        row["note"] = (
            f"no gap (under {stats.MIN_GAP}) at the full budget: more seeds cannot "
            "separate them, and the planned budget is spent"
        )
        return None
    steps = int(min(x.env_steps[-1] for x in curves[(c.env, c.better)]))
    need = stats.needed_budget(better, worse, min(have.values()), steps, full_steps[c.env])
    row["needed"] = asdict(need)
    return need


def _planned(claim: dict[str, Any], planned: dict[tuple[str, str], int]) -> bool:
    """Both sides of the claim have runs in the figure's planned matrix."""
    return all((claim["env"], claim[x]) in planned for x in ("better", "worse"))


def _ran_full(c: Claim, curves: dict[tuple[str, str], list[Curve]], full: dict[str, int]) -> bool:
    """Every run on both sides of the claim reached the figure's full budget."""
    ends = [x.env_steps[-1] for v in (c.better, c.worse) for x in curves[(c.env, v)]]
    return min(ends) >= full[c.env]


def _claim_scores(c: Claim, curves: dict[tuple[str, str], list[Curve]]) -> list[str]:
    if c.measure == AUC:
        return [AUC, AUC]
    return [score_name(curves[(c.env, x)]) for x in (c.better, c.worse)]


def write(
    figure: str, data: dict[str, Any], runs: Sequence[Run], out: Path, reps: int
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
    by_method = {f"{e}|{v}": np.array(scores(cs))[:, None] for (e, v), cs in curves.items()}
    return [path, *pngs, plots.profile(figure, str(data["title"]), by_method, out, reps)]


def print_summary(data: dict[str, Any]) -> None:
    for m in data["methods"]:
        iqm, mean = m["iqm"], m["mean"]
        med = m.get(f"steps_to_{THRESHOLD}_median")
        reached = sum(x is not None for x in m.get(f"steps_to_{THRESHOLD}", []))
        to = f"{med:,.0f}" if med is not None else "not reached"
        print(
            f"{m['env']:22s} {m['variant']:16s} IQM {iqm['point']:.2f} [{iqm['lo']:.2f}, "
            f"{iqm['hi']:.2f}]  mean {mean['point']:.2f} [{mean['lo']:.2f}, {mean['hi']:.2f}]"
            f" ({m.get('score', LAST_EVAL)})  to {THRESHOLD}: {to} ({reached}/{m['runs']} runs)"
            f"  {m['runs']} runs, {m['env_steps']} steps, {m['env_steps_per_s']} steps/s"
        )
    for f in data["findings"]:
        need = f.get("needed")
        tail = f" (needs ~{need['env_steps']} steps x {need['seeds']} seeds)" if need else ""
        print(f"{f['name']}: {f['verdict']}{tail}")
    if "core_hours" in data:
        print(
            f"{data['figure']}: {data['core_hours']} core-hours in {data['finished_runs']} "
            f"finished runs ({data['core_hours_shared']} of them in {data['shared_runs']} runs "
            "shared from other figures)"
        )

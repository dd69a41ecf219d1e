"""The Markdown tables of docs/reproduction.md and docs/extensions.md, made from the figures'
summary JSONs: per claim of each finding the IQM and mean with 95% bootstrap CIs of both
methods, the score they are of (`auc`, the mean eval over the run, for a learning-speed
claim), median steps to 0.9, the verdict and what an inconclusive claim needs; per finding
the core-hours and update TFLOP of its runs; a claim whose methods have no finished runs says
"not run yet" and the runs planned for it.

    python -m benchmarks.her_paper.multi_goal --report-only   # each figure: its summary
    python -m benchmarks.her_paper.tables [--out DIR] [--tag _tiny] [--figures NAME ...]

Nothing is trained or evaluated here: the summaries are what `--report-only` wrote.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from benchmarks.her_paper import cost, experiment, report, runner

HEAD = (
    "| claim (A > B) | A: IQM [95% CI] / mean [95% CI] | B: IQM [95% CI] / mean [95% CI] "
    "| score | steps to 0.9, A / B (median) | verdict | needs | core-h (update TFLOP) |\n"
    "|---|---|---|---|---|---|---|---|"
)


def estimate(e: dict[str, float]) -> str:
    return f"{e['point']:.2f} [{e['lo']:.2f}, {e['hi']:.2f}]"


def steps(m: dict[str, Any]) -> str:
    med = m.get("steps_to_0.9_median")
    runs = m.get("steps_to_0.9") or []
    reached = sum(s is not None for s in runs)
    text = "not reached" if med is None else f"{med:,.0f}"
    return f"{text} ({reached}/{len(runs)})" if runs else "-"


def planned_line(fig: experiment.Figure, env: str) -> str:
    return f"planned: {fig.seeds} seeds x {fig.budgets[env] / 1000:.0f}k env steps of each"


def claim_rows(fig: experiment.Figure, data: dict[str, Any] | None) -> list[str]:
    """One row per finding of `fig` and one per claim, from its summary (None: no runs); the
    claims against variants outside the planned matrix that did not run share one row."""
    methods = {(m["env"], m["variant"]): m for m in (data or {}).get("methods", [])}
    judged = {f["name"]: f for f in (data or {}).get("findings", [])}
    planned = {v.name for v in fig.planned}
    rows = []
    for finding in fig.findings:
        mine = judged.get(finding.name, {})
        used = {(c.env, x) for c in finding.claims for x in (c.better, c.worse)}
        ran = [methods[k] for k in used if k in methods]
        spent = f"{sum(m.get('core_hours', 0.0) for m in ran):.1f}" if ran else ""
        tflop = [m.get("update_tflop") for m in ran]
        if ran and None not in tflop:
            spent += f" ({sum(tflop):,.0f})"
        verdict = mine.get("verdict", "not run").replace("not run", "not run yet")
        part = mine.get("partial", "")
        rows.append(
            f"| **{finding.name}**: {finding.paper} | | | | | **{verdict}** | {part} | {spent} |"
        )
        claims = {(c["env"], c["better"], c["worse"]): c for c in mine.get("claims", [])}
        outside = []
        for c in finding.claims:
            a, b = methods.get((c.env, c.better)), methods.get((c.env, c.worse))
            if (a is None or b is None) and not {c.better, c.worse} <= planned:
                outside.append(c)
                continue
            rows.append(claim_row(fig, c, a, b, claims.get((c.env, c.better, c.worse))))
        if outside:
            names = sorted({x for c in outside for x in (c.better, c.worse)} - planned)
            rows.append(
                f"| {len(outside)} more claims, against {', '.join(names)} | | | | | not run "
                f"| not in the planned matrix: `--variants {' '.join(names)}` runs them | |"
            )
    return rows


def claim_row(
    fig: experiment.Figure,
    claim: report.Claim,
    a: dict[str, Any] | None,
    b: dict[str, Any] | None,
    judged: dict[str, Any] | None,
) -> str:
    speed = claim.measure == report.AUC
    label = f"{claim.env}: {claim.better} > {claim.worse}" + (" (learning speed)" if speed else "")
    if a is None or b is None or judged is None:
        return f"| {label} | | | | | not run yet | {planned_line(fig, claim.env)} | |"
    of = [m[report.AUC] if speed else m for m in (a, b)]
    both = [
        f"{estimate(e['iqm'])} / {estimate(e['mean'])} (n = {m['runs']})"
        for e, m in zip(of, (a, b), strict=True)
    ]
    names = [report.AUC] if speed else [m.get("score", "last_eval") for m in (a, b)]
    scores = " / ".join(dict.fromkeys(names))
    need = judged.get("needed")
    needs = f"{need['seeds']} seeds x {need['env_steps'] / 1000:.0f}k" if need else ""
    needs = judged.get("note", needs)
    if judged.get("incomplete"):
        needs = f"the rest of the planned runs ({judged['incomplete']})"
    return (
        f"| {label} | {both[0]} | {both[1]} | {scores} | {steps(a)} / {steps(b)} "
        f"| {judged['verdict']} | {needs} | |"
    )


SLIDE_CLAIM = "FetchSlide: best success up to epoch 50 >= the report's 0.712 - 0.1"


def slide_8workers_rows(fig: experiment.Figure, data: dict[str, Any] | None) -> list[str]:
    head = ["| claim | ours: mean [95% CI] | verdict | needs |", "|---|---|---|---|"]
    found = (data or {}).get("slide_8workers") or {}
    if found.get("verdict", "not run") == "not run":
        budget = f"{fig.seeds} seeds x {fig.budgets['FetchSlide-v4'] / 1000:.0f}k env steps"
        return [*head, f"| {SLIDE_CLAIM} | | not run yet | {budget} |"]
    best = found["best_up_to_epoch_50"]
    ours = f"{estimate(best)} ({len(best['runs'])} runs)"
    steps, seeds = found.get("needed_env_steps"), found.get("needed_seeds")
    need = "" if steps is None else f"{steps / 1000:,.0f}k env steps a seed"
    if steps is not None and seeds is not None:
        done = f"{found['finished_seeds']} of {found['planned_seeds']} finished"
        need = f"{seeds} seeds x {steps / 1000:,.0f}k env steps ({done})"
    return [*head, f"| {SLIDE_CLAIM} | {ours} | {found['verdict']} | {need} |"]


def section(fig: experiment.Figure, data: dict[str, Any] | None, tag: str) -> str:
    planned = (data or {}).get("budgets") or fig.budgets  # the budget the runs were made at
    budgets = ", ".join(f"{e} {s / 1000:,.0f}k" for e, s in planned.items())
    lines = [f"#### {fig.title} (`{fig.name}{tag}`)", ""]
    if data is None:
        lines.append(f"Budget {budgets}. No summary yet (no finished run).")
    else:
        recipe = ", ".join(data.get("recipe") or ["not recorded"])
        hours, shared = data.get("core_hours", 0.0), data.get("core_hours_shared", 0.0)
        tflop, tflop_shared = data.get("update_tflop"), data.get("update_tflop_shared")
        spent, other = f"{hours:.1f} core-hours", f"{shared:.1f} core-hours"
        if tflop is not None and tflop_shared is not None:
            spent += f" and {tflop:,.0f} update TFLOP"
            other += f" and {tflop_shared:,.0f} TFLOP"
        lines.append(
            f"Recipe {recipe}; budget {budgets}; {data['finished_runs']} of "
            f"{data['planned_runs']} planned runs finished, {data.get('shared_runs', 0)} of "
            f"them shared from other figures; {spent}, of which {other} were trained for "
            "another figure."
        )
    rows = (
        slide_8workers_rows(fig, data)
        if fig.name == "slide_8workers"
        else [HEAD, *claim_rows(fig, data)]
    )
    return "\n".join([*lines, "", *rows]) + "\n"


def main(argv: list[str] | None = None) -> str:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=runner.RESULTS, help="the figures' results folder")
    p.add_argument("--tag", default="", help="the figures' --tag (e.g. _tiny)")
    p.add_argument("--figures", nargs="+", help="only these figures (default: all)")
    args = p.parse_args(argv)
    parts = []
    for fig in cost.FIGURES:
        if args.figures and fig.name not in args.figures:
            continue
        path = args.out / f"{fig.name}{args.tag}_summary.json"
        parts.append(
            section(fig, json.loads(path.read_text()) if path.exists() else None, args.tag)
        )
    text = "\n".join(parts)
    print(text)
    return text


if __name__ == "__main__":
    main()

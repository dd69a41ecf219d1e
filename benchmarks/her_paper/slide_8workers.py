"""The 8-worker FetchSlide run of Borzillo and Cocci's DDPG+HER report: DDPG+HER future on
FetchSlide with 8 workers of 2 envs, baselines' schedule (50 cycles x 40 updates of 256 per
epoch, i.e. 40,000 env steps per epoch), 50 epochs; the report's highest success after 50
epochs is 0.712.

    python -m benchmarks.her_paper.slide_8workers               # 3 seeds x 2M env steps
    python -m benchmarks.her_paper.slide_8workers --seeds 1 --budget 1600 --cycles 1 --tag _tiny

The 8 workers run as their arithmetic in one process (`EIGHT_WORKERS`), not as 8 ranks: 16
envs, so a cycle collects the 16 episodes of 8 workers x 2 envs; one batch of 8 x 256, whose
mean-loss gradient is the mean of 8 workers' gradients over 256 each, which is what their
all-reduce applies on every rank (tests/test_distributed.py checks that both give the same
networks); 80 evaluation episodes, the 8 workers' 10 each; and a replay that keeps all 2M
transitions, as 8 workers' buffers of 1M each do. What stays different: the one replay draws
its 2,048 samples from all episodes, where each worker draws 256 from its own eighth. On the
2 cores of this project's machines, 8 ranks run 4 to a core and meet 40 times a cycle: on the
2-core AMD EPYC, quiet, the one process made 147 env steps/s (async envs; 138
with sync envs) against 89 for 8 ranks, 1.65x, so a seed takes 2.8 h of the whole machine
against 5.5 h (`python -m benchmarks.her_paper.slide_8workers_forms`,
benchmarks/results/slide_8workers_forms.json). On 8 or more cores the ranks are the natural form:
`hindsight train --preset baselines --env FetchSlide-v4 --workers 8 --total-steps 2000000`.

Compare in env steps (epochs), not wall time. Verdict: confirmed when the 95% CI of our best
success up to epoch 50 lies at or above 0.712 - TOLERANCE, refuted when it lies wholly below,
inconclusive otherwise (`stats.reference_verdict`), once every planned seed has finished
(before that: inconclusive). Runs cut before epoch 50 (`--budget`) can confirm but not
refute: a best so far is a lower bound on the best up to epoch 50.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any

import numpy as np

from benchmarks.her_paper import experiment, report, runner, stats

REPORTED = 0.712
"""The report's highest success rate within 50 epochs of FetchSlide (one run, 8 MPI workers)."""
TOLERANCE = 0.1
"""How far below 0.712 still counts as reproduced: one eval step of a 10-episode evaluation."""
EPOCHS, CYCLES, HORIZON = 50, 50, 50
WORKERS, ENVS, BATCH, EVAL_EPISODES = 8, 2, 256, 10
"""The report's workers, and what each had: envs, batch per update, eval episodes per epoch."""
STEPS_PER_EPOCH = CYCLES * WORKERS * ENVS * HORIZON  # 40,000
ONE_PROCESS = (
    *("--num-envs", str(WORKERS * ENVS), "--batch-size", str(WORKERS * BATCH)),
    *("--eval-episodes", str(WORKERS * EVAL_EPISODES)),
    *("--buffer-size", str(EPOCHS * STEPS_PER_EPOCH)),
    *("--set", "torch_threads=2"),
)
"""8 workers' arithmetic in one process (module docstring); how it steps its envs is left out."""
EIGHT_WORKERS = (*ONE_PROCESS, "--vector-mode", "async")
"""8 workers' arithmetic in one process (module docstring), on two torch threads (the run has
the machine to itself, runner.slots) with its 16 envs stepped in subprocesses: the fastest of
the forms measured (slide_8workers_forms)."""
FIGURE = experiment.Figure(
    name="slide_8workers",
    title="FetchSlide, DDPG+HER future, 8 workers (Borzillo and Cocci)",
    budgets={"FetchSlide-v4": EPOCHS * STEPS_PER_EPOCH},
    variants=(runner.Variant("her-future-k4", ("--strategy", "future", "--replay-k", "4")),),
    findings=(),
    extra=EIGHT_WORKERS,
    preset="baselines",
)


def compare(runs: Sequence[runner.Run], reps: int) -> dict[str, Any]:
    """Best success up to epoch 50 and the last eval up to epoch 50 (epoch 50 itself unless the
    run was cut: `epochs_reached` says how far each got), per run and with CIs."""
    curves = [report.read_curve(r.csv) for r in runs if r.marker.exists()]
    if not curves:
        return {"reported": REPORTED, "verdict": "not run"}
    per_epoch = STEPS_PER_EPOCH
    best, last = [], []
    for c in curves:
        upto = c.env_steps <= EPOCHS * per_epoch
        best.append(float(c.success[upto].max()))
        last.append(float(c.success[upto][-1]))
    est = stats.final_estimates(
        {"best": np.array(best)[:, None], "last": np.array(last)[:, None]}, reps
    )
    reached = [float(c.env_steps[-1]) / per_epoch for c in curves]
    verdict = stats.reference_verdict(est["best"]["mean"], REPORTED, TOLERANCE)
    if min(reached) < EPOCHS and verdict != "confirmed":
        # A best so far can only rise by epoch 50, and so can its CI: a run cut short may
        # confirm the report's number, never refute it.
        verdict = "inconclusive"
    if len(curves) < len(runs):
        # As every figure's claims: no verdict on some of the planned seeds (one seed's CI
        # is a point).
        verdict = "inconclusive"
    return {
        "reported": REPORTED,
        "tolerance": TOLERANCE,
        "planned_seeds": len(runs),
        "finished_seeds": len(curves),
        "epochs_reached": [round(r, 2) for r in reached],
        "needed_env_steps": EPOCHS * per_epoch if verdict == "inconclusive" else None,
        "needed_seeds": len(runs) if verdict == "inconclusive" else None,
        "best_up_to_epoch_50": {"runs": best, **est["best"]["mean"].as_dict()},
        "last_up_to_epoch_50": {"runs": last, **est["last"]["mean"].as_dict()},
        "verdict": verdict,
    }


def main(argv: Sequence[str] | None = None) -> None:
    args = experiment.parser(FIGURE).parse_args(argv)
    runs = experiment.plan(FIGURE, args)
    if not args.report_only:
        runner.execute(runs, args.jobs, experiment.deadline(args, runs), args.span)
    runs = experiment.scope(FIGURE, args)
    experiment.finalize(runs)
    name = FIGURE.name + args.tag
    data = report.summary(name, FIGURE.title, runs, (), FIGURE.budgets, args.reps)
    data["slide_8workers"] = compare(runs, args.reps)
    paths = report.write(name, data, runs, args.out, args.reps)
    (args.out / f"{name}_summary.json").write_text(json.dumps(data, indent=1) + "\n")
    print(json.dumps(data["slide_8workers"]))
    print(f"{name}: wrote {' '.join(p.name for p in paths)}")


if __name__ == "__main__":
    main()

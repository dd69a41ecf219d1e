"""The replay and learner extensions on FetchPush, each against the recipe
(`fetch-push`: DDPG+HER future k=4, 3x128 nets, 3-step returns, half of each batch drawn by
achieved-goal movement), 3 seeds at the Push budget of the paper figures.

    python -m benchmarks.her_paper.extensions_push            # 7 variants x 3 seeds x 384k
    python -m benchmarks.her_paper.extensions_push --budget 2000 --seeds 1 --tag _smoke

The baseline's arguments are those of multi_goal's `her-future-k4`, so its finished runs are
shared, not trained again (runner.share_finished). Each row adds one change to the recipe:

- nstep-real: the recipe's 3-step returns for samples that kept their real goal only,
  one-step targets for relabeled ones (`replay.n_step_goals=real`);
- lambda: MHER(lambda), the lambda-weighted mean of the 1..3-step targets
  (`replay.n_step_mode=lambda`);
- per-dimension: one sparse reward per goal coordinate and a critic with 3 outputs
  (`replay.reward_mode=per_dimension`);
- prioritized: prioritised replay by TD error (`replay.prioritized=true`). The sampler refuses
  it beside movement draws, so this row also sets `replay.movement_share=0`: prioritised draws
  replace the movement draws, and the row compares two ways of choosing what to replay;
- fresh: a quarter of each batch from the last cycle's episodes (`replay.fresh_frac=0.25`);
- gcsl: goal-conditioned supervised learning instead of DDPG (`--algo gcsl`), with the
  recipe's 3x128 net (`gcsl.hidden_sizes`) and the recipe's replay.

Each row has two findings: it ends higher (the final policy's 100-episode success), and it
learns faster (each run's mean periodic eval over the 384k steps, the area under its learning
curve). The recipe ends near 1.0 at this budget, so the first can at best be inconclusive for
an option that only speeds learning up; the second is where such an option shows.

docs/extensions.md holds the table (`python -m benchmarks.her_paper.tables`).
"""

from __future__ import annotations

from benchmarks.her_paper import experiment, multi_goal
from benchmarks.her_paper.report import Claim, Finding
from benchmarks.her_paper.runner import Variant

ENV = "FetchPush-v4"
(BASELINE,) = (v for v in multi_goal.VARIANTS if v.name == "her-future-k4")


def _on_top(*sets: str) -> tuple[str, ...]:
    return (*BASELINE.args, *(a for s in sets for a in ("--set", s)))


ROWS = (
    (Variant("nstep-real", _on_top("replay.n_step_goals=real")), "n-step with real goals"),
    (Variant("lambda", _on_top("replay.n_step_mode=lambda")), "lambda-returns"),
    (Variant("per-dimension", _on_top("replay.reward_mode=per_dimension")), "per-dimension"),
    (
        Variant("prioritized", _on_top("replay.prioritized=true", "replay.movement_share=0")),
        "prioritised replay (instead of the movement draws)",
    ),
    (Variant("fresh", _on_top("replay.fresh_frac=0.25")), "fresh fraction 0.25"),
    (
        Variant(
            "gcsl", (*BASELINE.args, "--algo", "gcsl", "--set", "gcsl.hidden_sizes=[128,128,128]")
        ),
        "GCSL",
    ),
)

FIGURE = experiment.Figure(
    name="extensions_push",
    title="Extensions on FetchPush, each against the fetch-push recipe",
    budgets={ENV: multi_goal.PUSH_STEPS},
    variants=(BASELINE, *(v for v, _ in ROWS)),
    findings=tuple(
        finding
        for v, label in ROWS
        for finding in (
            Finding(
                f"ext: {label}",
                f"{label} ({v.name}) ends with a higher success than the recipe (her-future-k4)",
                (Claim(ENV, v.name, BASELINE.name),),
            ),
            Finding(
                f"ext: {label}, speed",
                f"{label} ({v.name}) learns faster than the recipe: a higher mean eval success "
                "over the run (the area under its learning curve)",
                (Claim(ENV, v.name, BASELINE.name, measure="auc"),),
            ),
        )
    ),
)


def main() -> None:
    experiment.main(FIGURE)


if __name__ == "__main__":
    main()

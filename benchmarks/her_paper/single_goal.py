"""Paper Figure 4 (section 4.3): one goal per task (`hindsight train --single-goal`). DDPG,
DDPG + count-based exploration and DDPG+HER future (k=4) on FetchPush, 3 seeds each.

    python -m benchmarks.her_paper.single_goal               # ddpg, her-future-k4
    python -m benchmarks.her_paper.single_goal --variants ddpg+count
    python -m benchmarks.her_paper.single_goal --budget 4000 --cycles 2 --tag _tiny
    python -m benchmarks.her_paper.single_goal --variants ddpg-n1 ddpg-nomove ddpg-paper --seeds 1

The paper's DDPG fails push with one goal; the recipe's learns it. `ddpg-n1` (1-step returns)
and `ddpg-nomove` (no movement draws) each take one of the recipe's two departures from the
paper's DDPG away, to see which one lets it learn, and `ddpg-paper` takes both; they are
diagnostics outside the matrix.

The single goal is the one the task draws on reset(seed=0) (`hindsight.envs.single_goal`);
the object still starts at random.
"""

from __future__ import annotations

from benchmarks.her_paper import experiment, multi_goal
from benchmarks.her_paper.report import Claim, Finding
from benchmarks.her_paper.runner import Variant

DIAGNOSTICS = (
    Variant("ddpg-n1", ("--strategy", "none", "--set", "replay.n_step=1")),
    Variant("ddpg-nomove", ("--strategy", "none", "--set", "replay.movement_share=0")),
    Variant(
        "ddpg-paper",
        ("--strategy", "none", "--set", "replay.n_step=1", "--set", "replay.movement_share=0"),
    ),
)
"""DDPG without one or both of the recipe's departures from the paper's DDPG (Fig 4's open
question)."""

FIGURE = experiment.Figure(
    name="single_goal",
    title="One goal (paper Fig. 4)",
    budgets={"FetchPush-v4": multi_goal.PUSH_STEPS},
    variants=(*(v for v in multi_goal.VARIANTS if v.name != "her-final-k1"), *DIAGNOSTICS),
    findings=(
        Finding(
            "fig4: HER helps with a single goal",
            "DDPG+HER beats DDPG even when the goal is the same in every episode (section 4.3)",
            (
                Claim("FetchPush-v4", "her-future-k4", "ddpg"),
                Claim("FetchPush-v4", "her-future-k4", "ddpg+count"),
            ),
        ),
    ),
    extra=("--single-goal",),
    matrix=("ddpg", "her-future-k4"),
)


def main() -> None:
    experiment.main(FIGURE)


if __name__ == "__main__":
    main()

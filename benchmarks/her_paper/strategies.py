"""Paper Figure 6 (section 4.5): goal strategies final / future / episode / random for
k in {1, 2, 4, 8, 16} (relabel_prob = k / (k + 1)) on FetchPush, 2 seeds each.

    python -m benchmarks.her_paper.strategies                # MATRIX, the planned budget
    python -m benchmarks.her_paper.strategies --variants future-k2 future-k8

The finding is judged on final success: future with k = 4 against every strategy and k other
than future with k = 4 or 8 (the paper's "k = 4-8 is best").
"""

from __future__ import annotations

from benchmarks.her_paper import experiment, multi_goal
from benchmarks.her_paper.report import Claim, Finding
from benchmarks.her_paper.runner import Variant

STRATEGIES = ("final", "future", "episode", "random")
KS = (1, 2, 4, 8, 16)
VARIANTS = tuple(
    Variant(f"{s}-k{k}", ("--strategy", s, "--replay-k", str(k))) for s in STRATEGIES for k in KS
)
BEST = ("future-k4", "future-k8")
MATRIX = ("future-k1", "future-k4", "future-k16", "final-k4", "episode-k4", "random-k4")
"""The variants run by default: k = 1, 4, 16 of future and every other strategy at
k = 4; `--variants` runs any of the others."""

FIGURE = experiment.Figure(
    name="strategies",
    title="Goal strategies and k (paper Fig. 6)",
    budgets={"FetchPush-v4": multi_goal.PUSH_STEPS},
    variants=VARIANTS,
    findings=(
        Finding(
            "fig6: future with k = 4-8 is best",
            "future with k = 4 or 8 performs best; k above 8 degrades as too few real goals "
            "remain (section 4.5)",
            tuple(
                Claim("FetchPush-v4", "future-k4", v.name) for v in VARIANTS if v.name not in BEST
            ),
        ),
    ),
    seeds=2,
    matrix=MATRIX,
)


def main() -> None:
    experiment.main(FIGURE)


if __name__ == "__main__":
    main()

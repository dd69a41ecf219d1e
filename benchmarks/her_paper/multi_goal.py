"""Paper Figure 3 (section 4.2): multiple goals. DDPG, DDPG + count-based exploration,
DDPG+HER final (k=1: each transition replayed once more with the final goal) and DDPG+HER
future (k=4) on FetchPush and FetchPickAndPlace, 3 seeds each.

    python -m benchmarks.her_paper.multi_goal                # the planned budget
    python -m benchmarks.her_paper.multi_goal --envs FetchPush-v4 --budget 4000 --tag _tiny

The count-based baseline adds beta / sqrt(N) to every sampled reward, N the visits of the
5 cm cell of the object position after the step (`hindsight.replay.rewards.CountBonus`).
"""

from __future__ import annotations

from benchmarks.her_paper import experiment
from benchmarks.her_paper.report import Claim, Finding
from benchmarks.her_paper.runner import Variant

PUSH_STEPS = 384_000
"""The planned budget for every Push figure: 2x the median 192k env steps at which the
fetch-push recipe (3x128, 3-step returns, movement draws) first reached 0.9 eval success
(benchmarks/results/fetch_fetchpush.json, seeds 0-2)."""
PNP_STEPS = 848_000
"""FetchPickAndPlace's budget by the same rule: 2x the median 424k env steps at which the
fetch-pickandplace-grasp recipe (the fetch-push recipe with half the training episodes starting
with the box in the gripper, the paper's aid) first reached 0.9 eval success
(benchmarks/results/fetch_fetchpickandplace.json, seeds 0-2)."""
COUNT_BONUS = 0.5
"""beta of the count bonus (our choice; the paper does not state its value)."""
COUNT = ("--set", f"reward.count_bonus={COUNT_BONUS}", "--set", "reward.count_cell=0.05")
VARIANTS = (
    Variant("ddpg", ("--strategy", "none")),
    Variant("ddpg+count", ("--strategy", "none", *COUNT)),
    Variant("her-final-k1", ("--strategy", "final", "--replay-k", "1")),
    Variant("her-future-k4", ("--strategy", "future", "--replay-k", "4")),
)
ENVS = ("FetchPush-v4", "FetchPickAndPlace-v4")


def her_needed(
    envs: tuple[str, ...], hers: tuple[str, ...], others: tuple[str, ...]
) -> tuple[Claim, ...]:
    return tuple(Claim(e, h, o) for e in envs for h in hers for o in others)


FIGURE = experiment.Figure(
    name="multi_goal",
    title="Multiple goals (paper Fig. 3)",
    budgets={"FetchPush-v4": PUSH_STEPS, "FetchPickAndPlace-v4": PNP_STEPS},
    variants=VARIANTS,
    findings=(
        Finding(
            "fig3: HER is needed",
            "DDPG without HER fails on push and pick-and-place; DDPG+HER (final and future) "
            "solves them (section 4.2)",
            her_needed(ENVS, ("her-final-k1", "her-future-k4"), ("ddpg",)),
        ),
        Finding(
            "fig3: count-based exploration does not replace HER",
            "DDPG with count-based exploration makes no progress on push and pick-and-place "
            "(section 4.2)",
            her_needed(ENVS, ("her-final-k1", "her-future-k4"), ("ddpg+count",)),
        ),
    ),
)


def main() -> None:
    experiment.main(FIGURE)


if __name__ == "__main__":
    main()

"""Paper Figure 3 (section 4.2): multiple goals, DDPG vs DDPG + count-based exploration vs
DDPG+HER (final, k=1: each transition replayed once more with the final goal) vs DDPG+HER
(future, k=4), on the Fetch push, slide and pick-and-place tasks.

    python -m benchmarks.her_paper.multi_goal --quick
    python -m benchmarks.her_paper.multi_goal --envs FetchPush-v4 --seeds 2 --minutes 5

The count-based baseline adds beta / sqrt(N) to every reward, N the visits of the cell of the
object position after the step (`hindsight.replay.rewards.CountBonus`, which cites the scheme).
"""

from __future__ import annotations

from benchmarks.her_paper import runner

COUNT_BONUS = 0.5
"""beta of the count bonus (our choice; the paper does not state its value)."""

VARIANTS = (
    runner.Variant("ddpg", ("--strategy", "none")),
    runner.Variant(
        "ddpg+count",
        (
            "--strategy",
            "none",
            "--set",
            f"reward.count_bonus={COUNT_BONUS}",
            "--set",
            "reward.count_cell=0.05",
        ),
    ),  # fmt: skip
    runner.Variant("her-final-k1", ("--strategy", "final", "--replay-k", "1")),
    runner.Variant("her-future-k4", ("--strategy", "future", "--replay-k", "4")),
)

FULL = """full budget (the default without --quick / --steps / --minutes):
  3 tasks x 4 variants x 5 seeds = 60 runs of 200 epochs x 40,000 env steps (8M steps, the
  paper's epoch of 800 episodes); one process of 16 envs, batch 1024 and 3x64 nets stands in
  for the paper's 8 workers. About 450 env steps/s on one core here: ~5 h per run.
quick: FetchReach-v4, 2 seeds, 1,500 steps per run, ~2 minutes with 2 jobs."""


def main() -> None:
    args = runner.parser(__doc__.splitlines()[0], FULL).parse_args()
    runner.main("multi_goal", VARIANTS, args, "Multiple goals (paper Fig. 3)")


if __name__ == "__main__":
    main()

"""Paper Figure 4 (section 4.3): the same four learners when the goal is the same in every
episode (`hindsight train --single-goal`); HER should still beat DDPG, and learn slower than
with multiple goals (compare with multi_goal.png at the same budget).

    python -m benchmarks.her_paper.single_goal --quick
    python -m benchmarks.her_paper.single_goal --envs FetchPush-v4 --seeds 2 --minutes 3

The single goal is the one each task draws on reset(seed=0) (`hindsight.envs.single_goal`);
the object still starts at random.
"""

from __future__ import annotations

from benchmarks.her_paper import multi_goal, runner

VARIANTS = tuple(runner.Variant(v.name, (*v.args, "--single-goal")) for v in multi_goal.VARIANTS)

FULL = """full budget (the default without --quick / --steps / --minutes):
  3 tasks x 4 variants x 5 seeds = 60 runs of 200 epochs x 40,000 env steps each (8M steps),
  as multi_goal.py; ~5 h per run on one core here.
quick: FetchReach-v4, 2 seeds, 1,500 steps per run, ~2 minutes with 2 jobs."""


def main() -> None:
    args = runner.parser(__doc__.splitlines()[0], FULL).parse_args()
    runner.main("single_goal", VARIANTS, args, "One goal per task (paper Fig. 4)")


if __name__ == "__main__":
    main()

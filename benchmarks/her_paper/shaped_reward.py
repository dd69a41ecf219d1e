"""Paper Figure 5 (section 4.4): DDPG and DDPG+HER (future, k=4) trained on the shaped reward
r = lambda*|g - s_obj|^p - |g - s'_obj|^p, lambda in {0, 1}, p in {1, 2}
(`hindsight train --reward shaped`); the paper finds that neither learns. Success is still the
env's own `is_success`. A sparse-reward HER run is kept as a reference curve.

    python -m benchmarks.her_paper.shaped_reward --quick
    python -m benchmarks.her_paper.shaped_reward --envs FetchPush-v4 --seeds 2 --minutes 3

The sampler recomputes the shaped reward for every sampled transition with the goal it carries,
so relabeled transitions are rewarded for their new goal. Target clipping to [-1/(1-gamma), 0]
is turned off here: it assumes -1/0 rewards, and lambda = 1 rewards can be positive.
"""

from __future__ import annotations

from benchmarks.her_paper import runner

LEARNERS = (("ddpg", ("--strategy", "none")), ("her", ("--strategy", "future", "--replay-k", "4")))
SHAPES = ((0, 1), (0, 2), (1, 1), (1, 2))

VARIANTS = (
    *(
        runner.Variant(
            f"{name}-l{lam}p{p}",
            (
                *args,
                "--reward",
                "shaped",
                "--set",
                f"reward.shaped_lambda={lam}",
                "--set",
                f"reward.shaped_p={p}",
                "--set",
                "ddpg.clip_target=false",
            ),
        )  # fmt: skip
        for name, args in LEARNERS
        for lam, p in SHAPES
    ),
    runner.Variant("her-sparse", LEARNERS[1][1]),
)

FULL = """full budget (the default without --quick / --steps / --minutes):
  3 tasks x 9 variants (2 learners x 4 shaped rewards + sparse HER) x 5 seeds = 135 runs of
  200 epochs x 40,000 env steps (8M steps); ~5 h per run on one core here.
quick: FetchReach-v4, 2 seeds, 1,500 steps per run, ~3 minutes with 2 jobs."""


def main() -> None:
    args = runner.parser(__doc__.splitlines()[0], FULL).parse_args()
    runner.main("shaped_reward", VARIANTS, args, "Shaped rewards (paper Fig. 5)")


if __name__ == "__main__":
    main()

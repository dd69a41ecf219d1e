"""Paper Figure 5 (section 4.4): DDPG and DDPG+HER (future, k=4) with the sparse reward and with
the shaped reward r = lambda*|g - s_obj|^p - |g - s'_obj|^p, (lambda, p) in {(0,1), (1,1), (0,2),
(1,2)} (`hindsight train --reward shaped`), on FetchPush, 3 seeds each. Success is still the
env's own `is_success`.

    python -m benchmarks.her_paper.shaped_reward             # MATRIX, the planned budget

The sampler recomputes the shaped reward for every sampled transition with the goal it carries,
so relabeled transitions are rewarded for their new goal. Target clipping to [-1/(1-gamma), 0]
is off: it assumes -1/0 rewards, and lambda = 1 rewards can be positive.
"""

from __future__ import annotations

from benchmarks.her_paper import experiment, multi_goal
from benchmarks.her_paper.report import Claim, Finding
from benchmarks.her_paper.runner import Variant

LEARNERS = (("ddpg", ("--strategy", "none")), ("her", ("--strategy", "future", "--replay-k", "4")))
SHAPES = ((0, 1), (1, 1), (0, 2), (1, 2))


def shaped(lam: int, p: int) -> tuple[str, ...]:
    sets = (f"reward.shaped_lambda={lam}", f"reward.shaped_p={p}", "ddpg.clip_target=false")
    return ("--reward", "shaped", *(a for s in sets for a in ("--set", s)))


VARIANTS = (
    *(Variant(f"{name}-sparse", args) for name, args in LEARNERS),
    *(
        Variant(f"{name}-l{lam}p{p}", (*args, *shaped(lam, p)))
        for name, args in LEARNERS
        for lam, p in SHAPES
    ),
)

MATRIX = ("her-sparse", "her-l0p1", "her-l1p1")
"""The variants run by default (HER, sparse against the two shaped rewards that
matter most): the negative distance -|g - s'_obj| (lambda 0, p 1), the shaping most often
tried, and the progress |g - s_obj| - |g - s'_obj| (lambda 1, p 1), a potential-based shaping
(Ng et al. 1999, with gamma ~ 1) that in theory keeps the optimal policy. `--variants` runs
the others (DDPG and p = 2)."""

FIGURE = experiment.Figure(
    name="shaped_reward",
    title="Shaped rewards (paper Fig. 5)",
    budgets={"FetchPush-v4": multi_goal.PUSH_STEPS},
    variants=VARIANTS,
    findings=(
        Finding(
            "fig5: shaped rewards fail",
            "with any of the shaped rewards neither DDPG nor DDPG+HER solves push; sparse "
            "DDPG+HER does (section 4.4)",
            tuple(
                Claim("FetchPush-v4", "her-sparse", f"{name}-l{lam}p{p}")
                for name, _ in LEARNERS
                for lam, p in SHAPES
            ),
        ),
    ),
    matrix=MATRIX,
)


def main() -> None:
    experiment.main(FIGURE)


if __name__ == "__main__":
    main()

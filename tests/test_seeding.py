"""Seeding happens in one place and keeps runs and ranks apart."""

from __future__ import annotations


def test_neighbouring_seeds_and_ranks_get_unrelated_env_seeds():
    from hindsight.seeding import derive_seed

    # gymnasium seeds env i with seed + i: streams of 16 envs must not overlap across runs.
    starts = [derive_seed(s, r, "envs") for s in range(4) for r in range(4)]
    spans = sorted((x, x + 16) for x in starts)
    assert all(a_end <= b_start for (_, a_end), (b_start, _) in zip(spans, spans[1:], strict=False))
    assert derive_seed(1, 0, "envs") != derive_seed(1, 0, "eval")

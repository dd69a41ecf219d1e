"""Seeds for every generator of a run, derived from one run seed."""

from __future__ import annotations

import numpy as np


def derive_seed(seed: int, rank: int, stream: str) -> int:
    """Independent 31-bit seeds per (run seed, rank, stream). gymnasium seeds env i of a vector
    env with seed + i, so plain offsets such as seed + rank would make runs with neighbouring
    seeds share env streams; hashing through SeedSequence keeps every run and rank apart."""
    words = [seed, rank, *stream.encode()]
    return int(np.random.SeedSequence(words).generate_state(1)[0] >> 1)

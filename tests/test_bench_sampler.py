"""benchmarks.sampler runs against SB3's HerReplayBuffer again: a plain batch's optional
fields (None) no longer reach torch.as_tensor."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks import sampler
from tests.helpers import plain_her


def test_a_plain_batch_becomes_tensors_without_its_empty_fields():
    storage = sampler.fill_ours(*sampler.synthetic(4, 50))
    her = plain_her(lambda a, d, info: -np.ones(len(a), np.float32))
    batch = her.sample(storage, 32, np.random.default_rng(0))
    assert batch.weight is None  # the field that crashed the benchmark
    tensors = sampler.as_tensors(batch)
    assert len(tensors) == 8
    assert all(t.shape[0] == 32 for t in tensors)


@pytest.mark.slow
def test_the_comparison_with_sb3_runs_at_its_smallest_size():
    pytest.importorskip("stable_baselines3")
    figures = sampler.compare_with_sb3(transitions=500, calls=1)
    assert figures["transitions"] == 500
    for size in (256, 2048):
        assert float(figures[f"speedup_{size}"]) > 0

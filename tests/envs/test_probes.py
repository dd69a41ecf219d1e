"""Start-up probes of a goal env's functions (`envs.probes`)."""

from __future__ import annotations

import numpy as np
import pytest

from hindsight.envs.probes import ProbeError, probe_terminated


def test_a_constant_scalar_answer_is_a_continuing_task_not_a_broken_function():
    g = np.arange(16.0).reshape(16, 1)
    goals = (g, g + 1.0, g + 100.0)  # (goals, other goals, far goals)
    assert probe_terminated(lambda a, d, i: False, goals) == ("env", None)
    mode, warning = probe_terminated(lambda a, d, i: bool(np.linalg.norm(a - d) == 0), goals)
    assert warning is not None
    assert mode == "env_rowwise" and "not vectorised" in warning


def test_a_compute_terminated_of_the_wrong_shape_or_failing_is_a_probe_error_that_says_so():
    g = np.arange(16.0).reshape(16, 1)
    goals = (g, g + 1.0, g + 100.0)
    with pytest.raises(ProbeError, match=r"shape \(16, 1\).*shape \(16,\)"):
        probe_terminated(lambda a, d, i: np.zeros((16, 1), bool), goals)
    with pytest.raises(ProbeError, match="failed on a batch of 16 goals"):
        probe_terminated(lambda a, d, i: 1 / 0, goals)

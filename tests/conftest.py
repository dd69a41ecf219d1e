import os

import numpy as np
import pytest
import torch

os.environ.setdefault("MUJOCO_GL", "egl")
torch.set_num_threads(1)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(0)


def pytest_configure(config: pytest.Config) -> None:
    """No test is skipped silently: every run lists each skip with its reason (the
    gymnasium-robotics smoke test skips the mujoco-py envs this project cannot build)."""
    if "s" not in config.option.reportchars:
        config.option.reportchars += "s"

"""hindsight: goal-conditioned RL with Hindsight Experience Replay.

The names below load on first use, so that `hindsight --help` and `hindsight presets` start
without torch: `hindsight.train` imports the trainer, `hindsight.load` the policy.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from hindsight.buffer import HerReplay, TensorBatch, her_replay
    from hindsight.config import (
        DDPGConfig,
        DQNConfig,
        HerConfig,
        NormalizerConfig,
        SACConfig,
        TD3Config,
        TrainConfig,
    )
    from hindsight.policy import Policy, load
    from hindsight.training.runs import resume, train
    from hindsight.types import Run

_HOMES = {
    "DDPGConfig": "hindsight.config",
    "DQNConfig": "hindsight.config",
    "HerConfig": "hindsight.config",
    "NormalizerConfig": "hindsight.config",
    "SACConfig": "hindsight.config",
    "TD3Config": "hindsight.config",
    "TrainConfig": "hindsight.config",
    "HerReplay": "hindsight.buffer",
    "TensorBatch": "hindsight.buffer",
    "her_replay": "hindsight.buffer",
    "Policy": "hindsight.policy",
    "load": "hindsight.policy",
    "resume": "hindsight.training.runs",
    "train": "hindsight.training.runs",
    "Run": "hindsight.types",
}
"""Each public name and the module it lives in."""

__all__ = [
    "DDPGConfig",
    "DQNConfig",
    "HerConfig",
    "HerReplay",
    "NormalizerConfig",
    "Policy",
    "Run",
    "SACConfig",
    "TD3Config",
    "TensorBatch",
    "TrainConfig",
    "her_replay",
    "load",
    "resume",
    "train",
]
__version__ = "0.1.0"


def __getattr__(name: str) -> Any:
    """A public name, or a subpackage (`hindsight.config`), imported on first use."""
    if name not in _HOMES:
        try:
            return importlib.import_module(f"hindsight.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"hindsight.{name}":
                raise
            raise AttributeError(f"module 'hindsight' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(_HOMES[name]), name)
    globals()[name] = value
    return value

"""hindsight: goal-conditioned RL with Hindsight Experience Replay."""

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

__all__ = [
    "DDPGConfig",
    "DQNConfig",
    "HerConfig",
    "NormalizerConfig",
    "Policy",
    "Run",
    "SACConfig",
    "TD3Config",
    "TrainConfig",
    "load",
    "resume",
    "train",
]
__version__ = "0.1.0"

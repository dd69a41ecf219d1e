"""hindsight: goal-conditioned RL with Hindsight Experience Replay."""

from hindsight.config import DDPGConfig, HerConfig, NormalizerConfig, TrainConfig
from hindsight.policy import Policy, load
from hindsight.train import RunResult, train

__all__ = [
    "DDPGConfig",
    "HerConfig",
    "NormalizerConfig",
    "Policy",
    "RunResult",
    "TrainConfig",
    "load",
    "train",
]
__version__ = "0.1.0"

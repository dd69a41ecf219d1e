"""Episode storage, pure relabel strategies, the HER sampler and the running normaliser."""

from hindsight.replay.normalizer import GoalInputNormalizer, RunningNormalizer
from hindsight.replay.sampler import HerSampler, TransitionBatch
from hindsight.replay.storage import EpisodeBatch, EpisodeStorage

__all__ = [
    "EpisodeBatch",
    "EpisodeStorage",
    "GoalInputNormalizer",
    "HerSampler",
    "RunningNormalizer",
    "TransitionBatch",
]

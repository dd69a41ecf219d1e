"""Episode storage, pure relabel strategies, the HER sampler and sample-time rewards.
Nothing here imports torch: replay is numpy from the rollout's episodes to the learner's batch."""

from hindsight.replay.sampler import HerSampler
from hindsight.replay.storage import EpisodeStorage

__all__ = ["EpisodeStorage", "HerSampler"]

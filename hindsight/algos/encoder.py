"""A TransitionBatch as the learners take it: inputs encoded, the batch as tensors.

Every learner reads (observation, goal) through one `InputEncoder`: the observation is
encoded (normalised; `algos.stack` stacks frames, `algos.recurrent` runs a GRU), then the
normalised goal is concatenated after it, so a relabeled goal never invalidates the
observation's encoding (UVFA, paper section 2). `encode_batch` turns the batch into tensors
(`EncodedBatch`), from which every critic's target and loss are computed (`algos.losses`).
Actions reach [-1, 1] units through `ActionScale`.

Normaliser statistics are kept as sums (count, sum, sum of squares) so that several processes
can add theirs together exactly: `local_stats` -> (all-reduce elsewhere) -> `merge`.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import torch

from hindsight.config import NormalizerConfig
from hindsight.types import TransitionBatch


class RunningNormalizer:
    def __init__(self, size: int, config: NormalizerConfig | None = None) -> None:
        self.config = config or NormalizerConfig()
        self.sum = np.zeros(size, np.float64)
        self.sumsq = np.zeros(size, np.float64)
        self.count = 0.0
        self.mean = np.zeros(size, np.float32)
        self.std = np.ones(size, np.float32)

    def local_stats(self, x: np.ndarray) -> np.ndarray:
        """[2 * size + 1] vector (sum, sumsq, count) of a batch `x` [N, size], raw-clipped."""
        x = np.clip(x.reshape(-1, self.sum.shape[0]), -self.config.clip_obs, self.config.clip_obs)
        x = x.astype(np.float64)
        return np.concatenate([x.sum(0), np.square(x).sum(0), [float(x.shape[0])]])

    def merge(self, stats: np.ndarray) -> None:
        """Add statistics from `local_stats` (possibly summed over processes)."""
        n = self.sum.shape[0]
        self.sum += stats[:n]
        self.sumsq += stats[n : 2 * n]
        self.count += float(stats[2 * n])
        if self.count == 0:  # nothing seen yet: the identity, as when freshly built
            return
        mean = self.sum / max(self.count, 1.0)
        var = np.maximum(self.config.eps**2, self.sumsq / max(self.count, 1.0) - mean**2)
        self.mean = mean.astype(np.float32)
        self.std = np.sqrt(var).astype(np.float32)

    def update(self, x: np.ndarray) -> None:
        self.merge(self.local_stats(x))

    def normalize(self, x: np.ndarray) -> np.ndarray:
        clip_obs, clip = self.config.clip_obs, self.config.clip
        z = (np.clip(x, -clip_obs, clip_obs) - self.mean) / self.std
        return np.clip(z, -clip, clip).astype(np.float32, copy=False)

    def state_dict(self) -> dict[str, np.ndarray | float]:
        return {"sum": self.sum.copy(), "sumsq": self.sumsq.copy(), "count": self.count}

    def load_state_dict(self, state: dict[str, np.ndarray | float]) -> None:
        size = self.sum.shape[0]
        if np.shape(state["sum"]) != (size,):
            raise ValueError(f"normaliser size {np.shape(state['sum'])} != expected ({size},)")
        self.sum = np.zeros(size)
        self.sumsq = np.zeros(size)
        self.count = 0.0
        self.mean = np.zeros(size, np.float32)
        self.std = np.ones(size, np.float32)
        self.merge(
            np.concatenate(
                [np.asarray(state["sum"]), np.asarray(state["sumsq"]), [float(state["count"])]]  # type: ignore[list-item]
            )
        )


class GoalInputNormalizer:
    """Normalises (observation, goal) pairs into the UVFA input `obs || goal` (section 2)."""

    def __init__(self, obs_dim: int, goal_dim: int, config: NormalizerConfig | None = None):
        self.obs = RunningNormalizer(obs_dim, config)
        self.goal = RunningNormalizer(goal_dim, config)

    def encode(self, observation: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """[B, obs_dim + goal_dim] float32 network input."""
        return np.concatenate([self.obs.normalize(observation), self.goal.normalize(goal)], -1)

    def local_stats(self, observation: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """Both normalisers' sums in one flat vector, ready for a single all-reduce."""
        return np.concatenate([self.obs.local_stats(observation), self.goal.local_stats(goal)])

    def merge(self, stats: np.ndarray) -> None:
        split = 2 * self.obs.sum.shape[0] + 1
        self.obs.merge(stats[:split])
        self.goal.merge(stats[split:])

    def state_dict(self) -> dict[str, dict[str, np.ndarray | float]]:
        return {"obs": self.obs.state_dict(), "goal": self.goal.state_dict()}

    def load_state_dict(self, state: dict[str, dict[str, np.ndarray | float]]) -> None:
        self.obs.load_state_dict(state["obs"])
        self.goal.load_state_dict(state["goal"])


def as_tensor(x: np.ndarray, device: torch.device) -> torch.Tensor:
    return torch.as_tensor(np.ascontiguousarray(x, dtype=np.float32), device=device)


class EncodedBatch(NamedTuple):
    """A TransitionBatch as network-ready tensors: encoded inputs for t and t+1, reward
    [B, D] (D = 1 for scalar rewards) and discount [B, K] (K = 1 but for lambda-returns, whose
    `next_inputs` hold K rows per sample, row b * K + k); actions are left in env units;
    `weight` [B, 1] or None (all ones)."""

    inputs: torch.Tensor
    next_inputs: torch.Tensor
    action: torch.Tensor
    reward: torch.Tensor
    discount: torch.Tensor
    weight: torch.Tensor | None = None


class InputEncoder:
    """(observation, goal) -> the network input `encode(observation) || normalise(goal)`.

    Owns the normalisers, so a learner's preamble is one object: `out_dim` sizes the first
    layer, `encode` feeds acting, `encode_batch` feeds updates.
    """

    def __init__(
        self,
        obs_dim: int,
        goal_dim: int,
        config: NormalizerConfig | None = None,
        device: str | torch.device = "cpu",
    ) -> None:
        self.normalizer = GoalInputNormalizer(obs_dim, goal_dim, config)
        self.device = torch.device(device)
        self.out_dim = obs_dim + goal_dim

    def encode(self, observation: np.ndarray, goal: np.ndarray) -> torch.Tensor:
        """[B, out_dim] float32 tensor on the learner's device."""
        return as_tensor(self.normalizer.encode(observation, goal), self.device)

    def encode_batch(self, batch: TransitionBatch) -> EncodedBatch:
        """The batch as tensors: `encode_pair`'s inputs, then action, reward [B, D],
        discount [B, K] and weight [B, 1] on the learner's device."""
        inputs, next_inputs = self.encode_pair(batch)
        reward = as_tensor(batch.reward, self.device)
        discount = as_tensor(batch.discount, self.device)
        weight = batch.weight
        return EncodedBatch(
            inputs,
            next_inputs,
            as_tensor(batch.action, self.device),
            reward.unsqueeze(-1) if reward.ndim == 1 else reward,
            discount.unsqueeze(-1) if discount.ndim == 1 else discount,
            None if weight is None else as_tensor(weight, self.device).unsqueeze(-1),
        )

    def encode_pair(self, batch: TransitionBatch) -> tuple[torch.Tensor, torch.Tensor]:
        """Inputs [B, out_dim] for t and [B * K, out_dim] for the K bootstrap points (K = 1
        but for lambda-returns), with the batch's (maybe relabeled) goal, encoded in one call
        so both halves see the same statistics."""
        n = batch.observation.shape[0]
        next_obs, next_goal = batch.next_observation, batch.goal
        if next_obs.ndim == 3:  # K bootstrap points per sample
            next_goal = np.repeat(batch.goal, next_obs.shape[1], axis=0)
            next_obs = next_obs.reshape(-1, next_obs.shape[-1])
        both = self.encode(
            np.concatenate([batch.observation, next_obs]),
            np.concatenate([batch.goal, next_goal]),
        )
        return both[:n], both[n:]

    def begin_episodes(self, mask: np.ndarray) -> None:
        """Acting starts new episodes in the masked rows; a plain encoder keeps no memory."""

    def parameters(self) -> list[torch.nn.Parameter]:
        """The encoder's own weights, trained through the critic's loss (a GRU's); none here."""
        return []

    def target_pairs(self) -> list[tuple[torch.nn.Module, torch.nn.Module]]:
        """(target copy, online module) of the encoder's own weights, soft-updated with the
        critic's target (a GRU's); none here."""
        return []

    def to(self, device: torch.device) -> None:
        """Encode on `device` from now on (a snapshot for another process moves to cpu)."""
        self.device = device

    def local_stats(self, observation: np.ndarray, goal: np.ndarray) -> np.ndarray:
        return self.normalizer.local_stats(observation, goal)

    def merge(self, stats: np.ndarray) -> None:
        self.normalizer.merge(stats)

    def state_dict(self) -> dict[str, Any]:
        return self.normalizer.state_dict()

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.normalizer.load_state_dict(state)


class ActionScale:
    """Env actions in [low, high] -> the [-1, 1] units that tanh policies produce."""

    def __init__(self, low: np.ndarray, high: np.ndarray, device: torch.device) -> None:
        self._center = as_tensor((high + low) / 2.0, device)
        self._scale = as_tensor((high - low) / 2.0, device)

    def to_unit(self, action: torch.Tensor) -> torch.Tensor:
        return (action - self._center) / self._scale

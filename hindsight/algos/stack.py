"""The stacking encoder (encoder.stack = N): the last N observations, then the goal.

Input = normalise(o_{t-N+1}) || ... || normalise(o_t) || normalise(g). Every frame goes
through the one observation normaliser, and the goal comes after the whole stack, so a
relabeled goal never touches the stack (as for the plain encoder, UVFA section 2).

Updates read the stacks the sampler rebuilt from storage indices (`TransitionBatch.history`,
see `replay.stack`). Acting keeps its own frames, one row per env: `encode` pushes the new
observations, `begin_episodes(mask)` makes the masked rows start over, and a row starts by
repeating its first observation, the same padding the sampler uses at episode starts.
"""

from __future__ import annotations

import numpy as np
import torch

from hindsight.algos.encoder import InputEncoder, as_tensor
from hindsight.config import NormalizerConfig
from hindsight.types import TransitionBatch


class StackEncoder(InputEncoder):
    def __init__(
        self,
        obs_dim: int,
        goal_dim: int,
        stack: int,
        config: NormalizerConfig | None = None,
        device: str | torch.device = "cpu",
    ) -> None:
        if stack < 2:
            raise ValueError(f"a stack encoder needs stack >= 2 (got {stack}); 1 is the plain one")
        super().__init__(obs_dim, goal_dim, config, device)
        self.stack = stack
        self.out_dim = stack * obs_dim + goal_dim
        self.frames: np.ndarray | None = None
        """[E, stack, obs_dim] the acting rows' last observations, oldest first."""
        self.fresh: np.ndarray | None = None
        """[E] rows whose next observation starts an episode."""

    def begin_episodes(self, mask: np.ndarray) -> None:
        if self.frames is None or self.frames.shape[0] != mask.shape[0]:
            self.frames, self.fresh = None, None
        else:
            self.fresh = mask.copy() if self.fresh is None else self.fresh | mask

    def encode(self, observation: np.ndarray, goal: np.ndarray) -> torch.Tensor:
        """Acting: push `observation` [E, obs_dim] onto each row's frames, then encode."""
        first = np.repeat(observation[:, None], self.stack, axis=1)
        if self.frames is None or self.frames.shape[0] != observation.shape[0]:
            self.frames = first
        else:
            self.frames = np.concatenate([self.frames[:, 1:], observation[:, None]], axis=1)
            if self.fresh is not None:
                self.frames[self.fresh] = first[self.fresh]
        self.fresh = None
        return self.encode_stack(self.frames, goal)

    def encode_stack(self, frames: np.ndarray, goal: np.ndarray) -> torch.Tensor:
        """[B, stack, obs_dim] frames and [B, goal_dim] goals -> [B, out_dim]."""
        obs = self.normalizer.obs.normalize(frames).reshape(frames.shape[0], -1)
        return as_tensor(
            np.concatenate([obs, self.normalizer.goal.normalize(goal)], -1), self.device
        )

    def encode_pair(self, batch: TransitionBatch) -> tuple[torch.Tensor, torch.Tensor]:
        """The stacks of s_t and of each bootstrap state (`next_history` [B, N-1, obs_dim],
        or [B, K, N-1, obs_dim] for lambda-returns' K points), each then the goal."""
        if batch.history is None or batch.next_history is None:
            raise ValueError(
                f"encoder.stack={self.stack} needs stacked samples: build the sampler with "
                f"stack={self.stack} (build_parts does)"
            )
        n = len(batch)
        now = np.concatenate([batch.history, batch.observation[:, None]], axis=1)
        then = np.concatenate([batch.next_history, batch.next_observation[..., None, :]], -2)
        then = then.reshape(-1, self.stack, then.shape[-1])  # [B * K, N, obs_dim]
        goal = np.concatenate([batch.goal, np.repeat(batch.goal, then.shape[0] // n, axis=0)])
        both = self.encode_stack(np.concatenate([now, then]), goal)
        return both[:n], both[n:]

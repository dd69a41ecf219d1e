"""The recurrent encoder (encoder.kind = gru): a GRU over the observations, then the goal.

Input = h_t || normalise(g), with h_t = GRU(normalise(o_t), h_{t-1}) and h_{-1} = 0 at each
episode start. The goal never enters the GRU, so a relabeled goal leaves h_t valid: HER
relabels each row of a sequence on its own, as for the plain encoder (UVFA section 2).

Training (R2D2, Kapturowski et al. 2019, section 3) reads the sampler's windows
(`TransitionBatch.sequence`, see `replay.sequence`): the GRU starts from a zero state
`burn_in` steps before the trained rows and runs those steps without gradient; the rows'
losses then backpropagate through the following L steps only. No hidden state is stored, so
none goes stale: the price is that a window starting more than `burn_in` steps into its
episode begins from zero rather than from the true state, an approximation that shrinks as
burn_in grows (burn_in >= T - 1 replays each episode from its start and is exact).

The GRU learns from the critic's loss only (the learners add `parameters()` to the critic
optimiser and feed the actor detached inputs, as SAC-AE does for its encoder). TD targets
read a soft-updated target GRU (`target_pairs`), moved with the target critic they feed.
Acting keeps one hidden row per env; `begin_episodes(mask)` zeroes the masked rows.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import torch
from torch import nn

from hindsight.algos.encoder import EncodedBatch, InputEncoder, as_tensor
from hindsight.config import NormalizerConfig
from hindsight.types import SequenceWindow, TransitionBatch


class GRUEncoder(InputEncoder):
    def __init__(
        self,
        obs_dim: int,
        goal_dim: int,
        hidden: int,
        config: NormalizerConfig | None = None,
        device: str | torch.device = "cpu",
    ) -> None:
        super().__init__(obs_dim, goal_dim, config, device)
        self.gru = nn.GRUCell(obs_dim, hidden).to(self.device)
        self.gru_target = copy.deepcopy(self.gru).requires_grad_(False)
        self.out_dim = hidden + goal_dim
        self.hidden: torch.Tensor | None = None
        """[E, hidden] the acting rows' hidden states; None until the first step."""

    def parameters(self) -> list[nn.Parameter]:
        return list(self.gru.parameters())

    def target_pairs(self) -> list[tuple[nn.Module, nn.Module]]:
        return [(self.gru_target, self.gru)]

    def to(self, device: torch.device) -> None:
        super().to(device)
        self.gru.to(device)
        self.gru_target.to(device)
        self.hidden = None if self.hidden is None else self.hidden.to(device)

    def begin_episodes(self, mask: np.ndarray) -> None:
        if self.hidden is None or self.hidden.shape[0] != mask.shape[0]:
            self.hidden = None
        else:
            self.hidden[torch.as_tensor(mask, device=self.device)] = 0.0

    @torch.no_grad()
    def encode(self, observation: np.ndarray, goal: np.ndarray) -> torch.Tensor:
        """Acting: one GRU step per row of `observation` [E, obs_dim], then the goal. A new
        number of rows starts every row over (as `begin_episodes` would)."""
        x = as_tensor(self.normalizer.obs.normalize(observation), self.device)
        if self.hidden is None or self.hidden.shape[0] != x.shape[0]:
            self.hidden = x.new_zeros(x.shape[0], self.gru.hidden_size)
        self.hidden = self.gru(x, self.hidden)
        return torch.cat([self.hidden, self._goal(goal)], -1)

    def _goal(self, goal: np.ndarray) -> torch.Tensor:
        return as_tensor(self.normalizer.goal.normalize(goal), self.device)

    def unroll(self, cell: nn.GRUCell, window: SequenceWindow) -> torch.Tensor:
        """[S, W, hidden] the hidden state after each window position: zero until the
        episode starts, no gradient through the burn-in positions."""
        x = as_tensor(self.normalizer.obs.normalize(window.observation), self.device)
        started = torch.as_tensor(window.started, device=self.device).unsqueeze(-1)
        h = x.new_zeros(x.shape[0], cell.hidden_size)
        out = []
        for j in range(x.shape[1]):
            with torch.set_grad_enabled(torch.is_grad_enabled() and j >= window.burn_in):
                h = torch.where(started[:, j], cell(x[:, j], h), 0.0)
            out.append(h)
        return torch.stack(out, 1)

    def encode_batch(self, batch: TransitionBatch) -> EncodedBatch:
        """Rows of the windows' trained steps: online GRU states (with gradient) for t,
        target GRU states for t+1, each with the row's goal; padding rows are dropped, so
        the learner sees only real transitions (fewer than len(batch))."""
        window = batch.sequence
        if window is None:
            raise ValueError(
                "encoder.kind=gru needs sequence samples: build the sampler with "
                "sequence=(sequence_length, burn_in) (build_parts does)"
            )
        S, W = window.started.shape
        start, length = window.burn_in, W - window.burn_in - 1
        now = self.unroll(self.gru, window)[:, start : start + length]
        with torch.no_grad():
            then = self.unroll(self.gru_target, window)[:, start + 1 :]
        valid = torch.as_tensor(window.valid, device=self.device)
        goal = self._goal(batch.goal)[valid]
        hidden = self.gru.hidden_size
        reward = as_tensor(batch.reward, self.device)[valid]
        return EncodedBatch(
            torch.cat([now.reshape(S * length, hidden)[valid], goal], -1),
            torch.cat([then.reshape(S * length, hidden)[valid], goal], -1),
            as_tensor(batch.action, self.device)[valid],
            reward.unsqueeze(-1) if reward.ndim == 1 else reward,
            as_tensor(batch.discount, self.device)[valid].unsqueeze(-1),
        )

    def state_dict(self) -> dict[str, Any]:
        """The normaliser's sums (as the plain encoder's) plus both GRUs' weights."""
        return {
            **self.normalizer.state_dict(),
            "gru": self.gru.state_dict(),
            "gru_target": self.gru_target.state_dict(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if "gru" not in state:
            raise KeyError("gru: this state has no GRU weights (saved with encoder.kind=mlp?)")
        self.normalizer.load_state_dict(state)
        self.gru.load_state_dict(state["gru"])
        self.gru_target.load_state_dict(state["gru_target"])

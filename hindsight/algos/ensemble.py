"""An ensemble of critics run as one network, and the REDQ target over it (Chen et al. 2021).

`CriticEnsemble` holds N MLP critics of one shape with each layer's weights stacked
`[N, in, out]`, so one batched matmul per layer runs every member (or a chosen subset of them)
on the same rows. `subset_min` is REDQ's in-target minimisation: the smallest value of M
members drawn at random for each update, which keeps the overestimation of a max over actions
in check while N > M members keep the target's variance low (REDQ, section 3). The members'
loss against that one target is `losses.ensemble_td_loss`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torch import nn


class CriticEnsemble(nn.Module):
    """N critics Q_i(o || g, a): Linear (+ LayerNorm) + ReLU per hidden width, then a linear
    head, each member initialised as `common.mlp` initialises its layers (uniform in
    +-1/sqrt(fan_in), LayerNorm scale 1 and shift 0). Weights save as "weights.<layer>"
    [N, in, out], "biases.<layer>" [N, 1, out] and, with LayerNorm, "norm_scales.<layer>" and
    "norm_shifts.<layer>" [N, 1, width]."""

    def __init__(
        self,
        members: int,
        in_dim: int,
        hidden: Sequence[int],
        out_dim: int,
        layer_norm: bool = False,
    ) -> None:
        super().__init__()
        self.members = members
        widths = [in_dim, *hidden, out_dim]
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for fan_in, fan_out in zip(widths, widths[1:], strict=False):
            bound = 1.0 / math.sqrt(fan_in)
            self.weights.append(nn.Parameter(uniform((members, fan_in, fan_out), bound)))
            self.biases.append(nn.Parameter(uniform((members, 1, fan_out), bound)))
        norm_widths = list(hidden) if layer_norm else []
        self.norm_scales = nn.ParameterList(
            nn.Parameter(torch.ones(members, 1, w)) for w in norm_widths
        )
        self.norm_shifts = nn.ParameterList(
            nn.Parameter(torch.zeros(members, 1, w)) for w in norm_widths
        )

    def forward(self, x: torch.Tensor, members: torch.Tensor | None = None) -> torch.Tensor:
        """Q of every member, or of the `members` indexed [M], for rows `x` [B, in]:
        [N or M, B, out]."""
        h = x.unsqueeze(0)
        last = len(self.weights) - 1
        for i, (weight, bias) in enumerate(zip(self.weights, self.biases, strict=True)):
            if members is not None:
                weight, bias = weight[members], bias[members]
            h = torch.baddbmm(bias, h.expand(weight.shape[0], -1, -1), weight)
            if i == last:
                break
            if self.norm_scales:
                scale, shift = self.norm_scales[i], self.norm_shifts[i]
                if members is not None:
                    scale, shift = scale[members], shift[members]
                h = F.layer_norm(h, h.shape[-1:]) * scale + shift
            h = F.relu(h)
        return h

    def mean(self, x: torch.Tensor) -> torch.Tensor:
        """The ensemble's mean Q [B, out]: what the actor climbs (REDQ, Algorithm 1)."""
        return self(x).mean(0)

    def subset_min(self, x: torch.Tensor, size: int) -> torch.Tensor:
        """min over `size` members drawn without replacement from the N, a fresh draw at each
        call [B, out]; only the drawn members run. The draw uses torch's global CPU generator,
        which the run seeds and its checkpoints keep."""
        drawn = torch.randperm(self.members)[:size].to(x.device)
        return self(x, drawn).amin(0)


def uniform(shape: tuple[int, ...], bound: float) -> torch.Tensor:
    """Draws from U(-bound, bound): nn.Linear's default for weights and biases."""
    return torch.empty(shape).uniform_(-bound, bound)

"""Noisy networks for exploration (Fortunato et al. 2018), with one noise head per env.

`NoisyLinear` is y = (mu_w + sigma_w * eps_w) x + mu_b + sigma_b * eps_b with factorised noise
eps_w = f(eps_out) f(eps_in)^T, eps_b = f(eps_out), f(x) = sign(x) sqrt(|x|). Factorised noise
never builds a weight matrix per sample: sigma_w * eps_w x = f(eps_out) * (sigma_w (f(eps_in) * x)),
so each row of a batch can carry its own noise at the cost of one more matmul.

It holds `heads` stored noise samples (one per env, sharing mu and sigma): acting row i with
head i gives every env its own consistent perturbed policy for a whole episode, as one OU
process per env would. Three forwards, chosen explicitly:
- `forward` in train() mode: fresh noise per row (the learner's actor loss, so sigma learns);
- `forward` in eval() mode and `noise_free`: mu only (evaluation, the target actor);
- `forward_heads(x, heads)`: the stored noise of each row's head (exploring rollouts).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn


def scaled(x: torch.Tensor) -> torch.Tensor:
    """f(x) = sign(x) sqrt(|x|), the factorised noise transform."""
    return x.sign() * x.abs().sqrt()


class NoisyLinear(nn.Module):
    eps_in: torch.Tensor
    eps_out: torch.Tensor

    def __init__(self, in_features: int, out_features: int, heads: int, sigma0: float) -> None:
        super().__init__()
        bound = 1.0 / math.sqrt(in_features)
        self.weight_mu = nn.Parameter(
            torch.empty(out_features, in_features).uniform_(-bound, bound)
        )
        self.bias_mu = nn.Parameter(torch.empty(out_features).uniform_(-bound, bound))
        self.weight_sigma = nn.Parameter(torch.full((out_features, in_features), sigma0 * bound))
        self.bias_sigma = nn.Parameter(torch.full((out_features,), sigma0 * bound))
        self.register_buffer("eps_in", torch.zeros(heads, in_features))
        self.register_buffer("eps_out", torch.zeros(heads, out_features))
        """f(noise) of each head, [heads, in] and [heads, out]; zero until first drawn."""

    @property
    def heads(self) -> int:
        return int(self.eps_in.shape[0])

    def noise_free(self, x: torch.Tensor) -> torch.Tensor:
        return F.linear(x, self.weight_mu, self.bias_mu)

    def with_noise(
        self, x: torch.Tensor, eps_in: torch.Tensor, eps_out: torch.Tensor
    ) -> torch.Tensor:
        """Rows of `x` [B, in] each with their own factorised noise (`eps_in` [B, in],
        `eps_out` [B, out], already through f)."""
        noise = F.linear(x * eps_in, self.weight_sigma) + self.bias_sigma
        return self.noise_free(x) + noise * eps_out

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if not self.training:
            return self.noise_free(x)
        b = x.shape[0]
        eps_in = scaled(torch.randn(b, self.weight_mu.shape[1], device=x.device))
        eps_out = scaled(torch.randn(b, self.weight_mu.shape[0], device=x.device))
        return self.with_noise(x, eps_in, eps_out)

    def forward_heads(self, x: torch.Tensor, heads: torch.Tensor) -> torch.Tensor:
        return self.with_noise(x, self.eps_in[heads], self.eps_out[heads])

    @torch.no_grad()
    def renoise(self, heads: np.ndarray, rng: np.random.Generator) -> None:
        """Draw new noise for the heads in the bool mask `heads` [H]."""
        n = int(heads.sum())
        index = torch.as_tensor(np.flatnonzero(heads), device=self.eps_in.device)
        for buf in (self.eps_in, self.eps_out):
            fresh = torch.as_tensor(rng.standard_normal((n, buf.shape[1])), dtype=buf.dtype)
            buf[index] = scaled(fresh.to(buf.device))


class NoisyMLP(nn.Module):
    """An MLP of NoisyLinear layers with ReLU between them (the actor's network)."""

    def __init__(
        self, in_dim: int, hidden: Sequence[int], out_dim: int, heads: int, sigma0: float
    ) -> None:
        super().__init__()
        sizes = [in_dim, *hidden, out_dim]
        self.noisy = [
            NoisyLinear(a, b, heads, sigma0) for a, b in zip(sizes, sizes[1:], strict=False)
        ]
        """The layers in order (also registered through `layers`)."""
        self.layers = nn.ModuleList(self.noisy)

    @property
    def heads(self) -> int:
        return self.noisy[0].heads

    def _run(
        self, x: torch.Tensor, layer_fn: Callable[[NoisyLinear, torch.Tensor], torch.Tensor]
    ) -> torch.Tensor:
        for i, layer in enumerate(self.noisy):
            x = layer_fn(layer, x)
            if i < len(self.noisy) - 1:
                x = F.relu(x)
        return x

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self._run(x, lambda layer, h: layer(h))

    def noise_free(self, x: torch.Tensor) -> torch.Tensor:
        return self._run(x, lambda layer, h: layer.noise_free(h))

    def forward_heads(self, x: torch.Tensor, heads: torch.Tensor) -> torch.Tensor:
        return self._run(x, lambda layer, h: layer.forward_heads(h, heads))

    def renoise(self, heads: np.ndarray, rng: np.random.Generator, layer: int | None) -> None:
        """New noise for the masked heads in one layer, or in every layer when None."""
        chosen = self.noisy if layer is None else [self.noisy[layer % len(self.noisy)]]
        for module in chosen:
            module.renoise(heads, rng)

"""Small pure helpers shared by learners, and the Learner protocol the trainer relies on."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, Protocol

import numpy as np
import torch
from torch import nn

from hindsight.replay.normalizer import GoalInputNormalizer
from hindsight.replay.sampler import TransitionBatch

GradientHook = Callable[[Sequence[torch.Tensor]], None]
"""Called between backward() and step() with the parameters; distributed training plugs its
gradient all-reduce in here, so no learner knows about processes."""


def no_gradient_sync(params: Sequence[torch.Tensor]) -> None:
    """The single-process gradient hook: gradients are already what they should be."""


class Learner(Protocol):
    normalizer: GoalInputNormalizer

    def act(
        self, observation: np.ndarray, goal: np.ndarray, explore: bool, rng: np.random.Generator
    ) -> np.ndarray: ...

    def update(self, batch: TransitionBatch) -> dict[str, float]: ...

    def update_targets(self) -> None: ...

    def state_dict(self) -> dict[str, Any]: ...

    def load_state_dict(self, state: dict[str, Any]) -> None: ...


def mlp(in_dim: int, hidden: Sequence[int], out_dim: int) -> nn.Sequential:
    layers: list[nn.Module] = []
    for width in hidden:
        layers += [nn.Linear(in_dim, width), nn.ReLU()]
        in_dim = width
    layers.append(nn.Linear(in_dim, out_dim))
    return nn.Sequential(*layers)


@torch.no_grad()
def polyak_update(target: nn.Module, source: nn.Module, polyak: float) -> None:
    """target <- polyak * target + (1 - polyak) * source."""
    t_params: list[torch.Tensor] = list(target.parameters())
    s_params: list[torch.Tensor] = list(source.parameters())
    torch._foreach_mul_(t_params, polyak)
    torch._foreach_add_(t_params, s_params, alpha=1.0 - polyak)


def td_target(
    reward: torch.Tensor,
    terminated: torch.Tensor,
    next_value: torch.Tensor,
    gamma: float,
    clip: bool,
) -> torch.Tensor:
    """r + gamma (1 - terminated) Q'; optionally clipped to [-1/(1-gamma), 0], the range of
    discounted sums of -1/0 rewards (baselines' clip_return with clip_pos_returns)."""
    target = reward + gamma * (1.0 - terminated) * next_value
    if clip:
        target = target.clamp(-1.0 / (1.0 - gamma), 0.0)
    return target


def optimizer_step(
    loss: torch.Tensor,
    optimizer: torch.optim.Optimizer,
    params: Sequence[torch.Tensor],
    grad_hook: GradientHook,
) -> None:
    """One gradient step on `params` only: autograd.grad skips gradients of modules the loss
    merely passes through (the critic, in the actor's loss)."""
    grads = torch.autograd.grad(loss, params)
    for param, grad in zip(params, grads, strict=True):
        param.grad = grad
    grad_hook(params)
    optimizer.step()


def as_tensor(x: np.ndarray, device: torch.device) -> torch.Tensor:
    return torch.as_tensor(np.ascontiguousarray(x, dtype=np.float32), device=device)

"""Small pure helpers shared by learners, and the Learner protocol the trainer relies on."""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NamedTuple, Protocol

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


Autocast = Callable[[], contextlib.AbstractContextManager[Any]]
"""Opens the mixed-precision region of an update: network forwards only (see `autocast`)."""


def cpu_has_bf16() -> bool:
    """Native bf16 matrix units on this CPU: AMX-BF16 or AVX512-BF16 (Linux cpuinfo flags).
    Without them torch emulates bf16 matmuls, which is slower than fp32."""
    try:
        flags = Path("/proc/cpuinfo").read_text()
    except OSError:
        return False
    return "amx_bf16" in flags or "avx512_bf16" in flags


def resolve_precision(precision: str, device: str) -> str:
    """The precision a learner on `device` will use: bf16 only where the hardware has it (a
    CUDA GPU with bf16, or a CPU with AMX/AVX512-BF16); else fp32, with a one-line note."""
    if precision != "bf16":
        return "fp32"
    kind = torch.device(device).type
    has = torch.cuda.is_bf16_supported() if kind == "cuda" else kind == "cpu" and cpu_has_bf16()
    if not has:
        cap = torch.backends.cpu.get_cpu_capability() if kind == "cpu" else kind
        print(f"precision bf16: no native bf16 on this {kind} ({cap}); using fp32", file=sys.stderr)
        return "fp32"
    return "bf16"


def autocast(precision: str, device: torch.device) -> Autocast:
    """A factory of the update's autocast region. Under bf16 the network forwards run in
    bfloat16; weights, Adam state, gradients, TD targets, losses and the normaliser stay fp32
    (callers cast network outputs back with `.float()` before targets and losses)."""
    if precision == "bf16":
        return lambda: torch.autocast(device.type, dtype=torch.bfloat16)
    return contextlib.nullcontext


def mlp(
    in_dim: int, hidden: Sequence[int], out_dim: int, layer_norm: bool = False
) -> nn.Sequential:
    """Linear (+ LayerNorm) + ReLU per hidden width, then a linear head."""
    layers: list[nn.Module] = []
    for width in hidden:
        norm: list[nn.Module] = [nn.LayerNorm(width)] if layer_norm else []
        layers += [nn.Linear(in_dim, width), *norm, nn.ReLU()]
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


class BatchTensors(NamedTuple):
    """A TransitionBatch as network-ready tensors: UVFA inputs for t and t+1, [B, 1] columns."""

    inputs: torch.Tensor
    next_inputs: torch.Tensor
    action: torch.Tensor
    reward: torch.Tensor
    terminated: torch.Tensor


def batch_tensors(
    normalizer: GoalInputNormalizer, batch: TransitionBatch, device: torch.device
) -> BatchTensors:
    """Normalise observation and next observation with the batch's (maybe relabeled) goal in
    one call, so both halves see the same statistics; actions are left in env units."""
    n = len(batch)
    both = as_tensor(
        normalizer.encode(
            np.concatenate([batch.observation, batch.next_observation]),
            np.concatenate([batch.goal, batch.goal]),
        ),
        device,
    )
    return BatchTensors(
        both[:n],
        both[n:],
        as_tensor(batch.action, device),
        as_tensor(batch.reward, device).unsqueeze(-1),
        as_tensor(batch.terminated, device).unsqueeze(-1),
    )


class ActionScale:
    """Maps env actions in [low, high] to the [-1, 1] units that tanh policies produce."""

    def __init__(self, low: np.ndarray, high: np.ndarray, device: torch.device) -> None:
        self.center = (high + low) / 2.0
        self.scale = (high - low) / 2.0
        self._center_t = as_tensor(self.center, device)
        self._scale_t = as_tensor(self.scale, device)

    def to_unit(self, action: torch.Tensor) -> torch.Tensor:
        return (action - self._center_t) / self._scale_t

    def to_env(self, u: np.ndarray) -> np.ndarray:
        return (self.center + self.scale * u).astype(np.float32)


def gaussian_exploration(
    u: np.ndarray, noise_eps: float, random_eps: float, rng: np.random.Generator
) -> np.ndarray:
    """Baselines' recipe in [-1, 1] units: add N(0, noise_eps) noise and clip; then, with
    probability random_eps per row, replace the action by a uniform random one."""
    u = np.clip(u + noise_eps * rng.standard_normal(u.shape), -1.0, 1.0)
    random_u = rng.uniform(-1.0, 1.0, size=u.shape)
    take_random = rng.random((u.shape[0], 1)) < random_eps
    return np.where(take_random, random_u, u)


def gather_state(owner: object, names: Sequence[str]) -> dict[str, Any]:
    """state_dict() of each named attribute (modules, optimisers, normaliser), in one dict."""
    return {name: getattr(owner, name).state_dict() for name in names}


def scatter_state(owner: object, state: dict[str, Any], names: Sequence[str]) -> None:
    """The inverse of `gather_state`; a missing part raises KeyError naming it."""
    for name in names:
        getattr(owner, name).load_state_dict(state[name])

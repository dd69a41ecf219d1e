"""Small pure helpers shared by the learners: networks (`mlp`, `TwinCritics`), soft target
updates, optimiser steps, precision and state. The losses are in `algos.losses`."""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import torch
from torch import nn

GradientHook = Callable[[Sequence[torch.Tensor]], None]
"""Called between backward() and step() with the parameters; distributed training plugs its
gradient all-reduce in here, so no learner knows about processes."""


def no_gradient_sync(params: Sequence[torch.Tensor]) -> None:
    """The single-process gradient hook: gradients are already what they should be."""


Autocast = Callable[[], contextlib.AbstractContextManager[Any]]
"""Opens the mixed-precision region of an update: network forwards only (see `autocast`)."""


def cpu_has_bf16() -> bool:
    """Native bf16 matrix units on this CPU: AMX-BF16 or AVX512-BF16 (Linux cpuinfo flags).
    Without them torch emulates bf16 matmuls, which is far slower than fp32."""
    try:
        flags = Path("/proc/cpuinfo").read_text()
    except OSError:
        return False
    return "amx_bf16" in flags or "avx512_bf16" in flags


def resolve_precision(precision: str, device: str) -> str:
    """The precision a learner on `device` will use. bf16: only where the hardware has it (a
    CUDA GPU with bf16, or a CPU with AMX/AVX512-BF16), else fp32 with a one-line note. auto:
    bf16 on a CPU with native bf16 (where it was measured to halve the update time), fp32 on
    any other CPU or a GPU, silently."""
    kind = torch.device(device).type
    if precision == "auto":
        return "bf16" if kind == "cpu" and cpu_has_bf16() else "fp32"
    if precision != "bf16":
        return "fp32"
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
def soft_update(target: nn.Module, source: nn.Module, tau: float) -> None:
    """target <- (1 - tau) * target + tau * source; tau = 1 copies."""
    t_params: list[torch.Tensor] = list(target.parameters())
    s_params: list[torch.Tensor] = list(source.parameters())
    torch._foreach_mul_(t_params, 1.0 - tau)
    torch._foreach_add_(t_params, s_params, alpha=tau)


class TwinCritics(nn.ModuleList):
    """TD3's and SAC's two critics Q_i(o || g, a) of one shape (Fujimoto et al. 2018, 4.1);
    a ModuleList, so their weights save under "0.*" and "1.*"."""

    def __init__(self, in_dim: int, hidden: Sequence[int], out_dim: int) -> None:
        super().__init__([mlp(in_dim, hidden, out_dim) for _ in range(2)])

    def values(
        self, inputs: torch.Tensor, action: torch.Tensor, cast: Autocast
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """(Q_1, Q_2) [B, D] in fp32, the forwards under `cast`."""
        sa = torch.cat([inputs, action], -1)
        with cast():
            return self[0](sa).float(), self[1](sa).float()

    def smaller(self, inputs: torch.Tensor, action: torch.Tensor, cast: Autocast) -> torch.Tensor:
        """min(Q_1, Q_2): the twin target, and SAC's actor objective."""
        return torch.min(*self.values(inputs, action, cast))


FUSED_ADAM_DEVICES = ("cpu", "cuda")
"""Devices whose torch has a fused Adam kernel we rely on."""


def adam(params: Iterable[torch.Tensor], lr: float) -> torch.optim.Adam:
    """Adam over `params`, with torch's fused kernel where their device has one: one pass
    over all tensors instead of a Python loop per tensor, the same update rule. On a CPU it
    takes the Adam step of SAC's twin 3x256 critics from about 0.9 to 0.3 ms. A checkpoint's
    optimiser state carries its own choice, so a run resumed from an older checkpoint keeps
    stepping as it did."""
    params = list(params)
    fused = bool(params) and all(p.device.type in FUSED_ADAM_DEVICES for p in params)
    return torch.optim.Adam(params, lr=lr, fused=fused or None)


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


def gather_state(owner: object, names: Sequence[str]) -> dict[str, Any]:
    """state_dict() of each named attribute (modules, optimisers, normaliser), in one dict."""
    return {name: getattr(owner, name).state_dict() for name in names}


def scatter_state(owner: object, state: dict[str, Any], names: Sequence[str]) -> None:
    """The inverse of `gather_state`; a missing part raises KeyError naming it."""
    for name in names:
        getattr(owner, name).load_state_dict(state[name])

"""Small pure helpers shared by the learners."""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import torch
import torch.nn.functional as F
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
def soft_update(target: nn.Module, source: nn.Module, tau: float) -> None:
    """target <- (1 - tau) * target + tau * source; tau = 1 copies."""
    t_params: list[torch.Tensor] = list(target.parameters())
    s_params: list[torch.Tensor] = list(source.parameters())
    torch._foreach_mul_(t_params, 1.0 - tau)
    torch._foreach_add_(t_params, s_params, alpha=tau)


def td_target(
    reward: torch.Tensor,
    discount: torch.Tensor,
    next_value: torch.Tensor,
    bounds: tuple[float, float] | None,
) -> torch.Tensor:
    """r + discount * V'; clipped to `bounds` when given (for -1/0 rewards baselines'
    [-1/(1-gamma), 0], the range of their discounted sums: clip_return with clip_pos_returns).
    The discount is data: gamma^n, or 0 where the goal's episode ended.

    Shapes: reward [B, D], discount [B, K], next_value [B * K, D]. With K > 1 bootstrap points
    (lambda-returns) the target is r + sum_k discount_k V'_k."""
    if discount.shape[-1] == 1:
        target = reward + discount * next_value
    else:
        B, K = discount.shape
        target = reward + (discount.unsqueeze(-1) * next_value.view(B, K, -1)).sum(1)
    if bounds is not None:
        target = target.clamp(*bounds)
    return target


def td_loss(
    q: torch.Tensor, target: torch.Tensor, weight: torch.Tensor | None, huber: bool = False
) -> tuple[torch.Tensor, torch.Tensor | None]:
    """(the mean squared, or Huber, loss of q against target [B, D], None); under
    prioritised replay (`weight` [B, 1] given), `weighted_td_loss`."""
    if weight is None:
        loss_fn = F.smooth_l1_loss if huber else F.mse_loss
        return loss_fn(q, target), None
    return weighted_td_loss(q, target, weight, huber)


def weighted_td_loss(
    q: torch.Tensor, target: torch.Tensor, weight: torch.Tensor, huber: bool = False
) -> tuple[torch.Tensor, torch.Tensor]:
    """(mean of weight * per-sample loss, per-sample |TD error| [B] detached) for q and
    target [B, D]: prioritised replay's importance-weighted loss and its new priorities."""
    error = q - target
    elementwise = F.smooth_l1_loss(q, target, reduction="none") if huber else error.pow(2)
    loss = (weight * elementwise.mean(-1, keepdim=True)).mean()
    return loss, error.detach().abs().mean(-1)


def twin_critic_loss(
    q1: torch.Tensor, q2: torch.Tensor, target: torch.Tensor, weight: torch.Tensor | None
) -> tuple[torch.Tensor, torch.Tensor | None]:
    """TD3/SAC's loss of both critics against one target, and, under prioritised replay
    (`weight` given), the per-sample |TD error| averaged over the two critics."""
    loss1, td1 = td_loss(q1, target, weight)
    loss2, td2 = td_loss(q2, target, weight)
    return loss1 + loss2, None if td1 is None or td2 is None else (td1 + td2) / 2


def tanh_actor_loss(
    actor: nn.Module, critic: nn.Module, inputs: torch.Tensor, action_l2: float, cast: Autocast
) -> torch.Tensor:
    """DDPG's and TD3's actor loss -Q(s, pi(s)) + action_l2 * mean(pi^2), pi = tanh(actor),
    forwards under `cast`. The inputs are detached: the actor's loss never trains the
    encoder."""
    inputs = inputs.detach()
    with cast():
        pi = torch.tanh(actor(inputs)).float()
        q_pi = critic(torch.cat([inputs, pi], -1)).float()
    return -q_pi.mean() + action_l2 * pi.pow(2).mean()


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

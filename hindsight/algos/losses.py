"""The losses of the learners: the TD target, the critics' losses and the tanh actor's loss.

Every critic's target is `td_target(reward, discount, V')` with the discount as the data the
sampler set (gamma^k, or 0 where the goal's episode ended), and its loss `td_loss`, weighted
under prioritised replay (`weighted_td_loss`, which also gives the new priorities). TD3 and
SAC train two critics against one target (`twin_critic_loss`), a DDPG critic ensemble its N
members (`ensemble_td_loss`); DDPG and TD3 train their actor by `tanh_actor_loss`.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
import torch.nn.functional as F
from torch import nn

from hindsight.algos.common import Autocast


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


def ensemble_td_loss(
    q: torch.Tensor, target: torch.Tensor, weight: torch.Tensor | None
) -> tuple[torch.Tensor, torch.Tensor | None]:
    """The sum over members of each member's mean squared error against the one target, as
    each would be trained alone (TD3's twin loss for N = 2), for q [N, B, D] and target
    [B, D]; under prioritised replay (`weight` [B, 1]) each error is importance-weighted and
    the per-sample |TD error| [B] is the members' mean."""
    error = q - target
    per_row = error.pow(2).mean(-1, keepdim=True)
    if weight is not None:
        per_row = weight * per_row
    loss = per_row.mean(dim=(1, 2)).sum()
    return loss, None if weight is None else error.detach().abs().mean(dim=(0, 2))


def tanh_actor_loss(
    actor: nn.Module,
    critic: Callable[[torch.Tensor], torch.Tensor],
    inputs: torch.Tensor,
    action_l2: float,
    cast: Autocast,
) -> torch.Tensor:
    """DDPG's and TD3's actor loss -Q(s, pi(s)) + action_l2 * mean(pi^2), pi = tanh(actor),
    forwards under `cast`; `critic` maps (o || g || a) rows to Q [B, D] (a critic ensemble's
    mean). The inputs are detached: the actor's loss never trains the encoder."""
    inputs = inputs.detach()
    with cast():
        pi = torch.tanh(actor(inputs)).float()
        q_pi = critic(torch.cat([inputs, pi], -1)).float()
    return -q_pi.mean() + action_l2 * pi.pow(2).mean()

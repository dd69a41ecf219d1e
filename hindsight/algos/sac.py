"""SAC (Haarnoja et al. 2018, with automatic temperature) over UVFA inputs.

A tanh-squashed Gaussian actor, twin critics with the soft target
`r + discount * (min Q'(s', a') - alpha log pi(a'|s'))`, and alpha tuned so the
policy's entropy stays near `target_entropy`. Normaliser, target clipping and action L2 are the
same options as DDPG's; exploration is the stochastic policy itself, evaluation its mean.

Critic targets are soft-updated inside `update()` after every gradient step (tau small), as SAC
is usually run: the soft target is only consistent when the target critics trail the online
ones by a fixed number of gradient steps, not by a cycle whose length the trainer picks. There
is no actor target, so `update_targets()` is a no-op.
"""

from __future__ import annotations

import copy
import math
from typing import Any

import torch
import torch.nn.functional as F

from hindsight.algos.actors import SquashedGaussianActor
from hindsight.algos.common import (
    GradientHook,
    RecordsTDErrors,
    autocast,
    gather_state,
    mlp,
    no_gradient_sync,
    optimizer_step,
    scatter_state,
    soft_update,
    td_target,
    twin_critic_loss,
)
from hindsight.algos.encoder import ActionScale, GoalInputNormalizer, InputEncoder
from hindsight.config import SACConfig
from hindsight.types import GoalEnvInfo, TransitionBatch

STATE = (
    "actor",
    "critics",
    "critics_target",
    "actor_optim",
    "critic_optim",
    "alpha_optim",
    "normalizer",
)


def squashed_sample(
    mean: torch.Tensor, log_std: torch.Tensor, deterministic: bool = False
) -> tuple[torch.Tensor, torch.Tensor]:
    """(u = tanh(x), log pi(u)) for x ~ N(mean, std), u in [-1, 1]^d, log-prob [B, 1].

    The tanh correction log(1 - tanh(x)^2) is written as 2 (log 2 - x - softplus(-2x)), which
    stays finite where tanh saturates.
    """
    x = mean if deterministic else mean + log_std.exp() * torch.randn_like(mean)
    gauss = -0.5 * ((x - mean) / log_std.exp()).pow(2) - log_std - 0.5 * math.log(2 * math.pi)
    correction = 2.0 * (math.log(2.0) - x - F.softplus(-2.0 * x))
    return torch.tanh(x), (gauss - correction).sum(-1, keepdim=True)


class SAC(RecordsTDErrors):
    def __init__(
        self,
        config: SACConfig,
        env_info: GoalEnvInfo,
        encoder: InputEncoder,
        target_bounds: tuple[float, float] | None = None,
        grad_hook: GradientHook = no_gradient_sync,
        reward_dim: int = 1,
        precision: str = "fp32",
    ) -> None:
        if env_info.discrete_actions is not None:
            raise ValueError("SAC needs a continuous (Box) action space; use --algo dqn")
        self.config = config
        self.encoder = encoder
        self.target_bounds = target_bounds
        self.grad_hook = grad_hook
        device = encoder.device
        self.precision = precision
        """fp32 or bf16 (autocast forwards); `resolve_precision` checks the hardware first."""
        self.autocast = autocast(precision, device)
        self.actions = ActionScale(env_info.action_low, env_info.action_high, device)
        in_dim, act_dim = encoder.out_dim, env_info.action_dim
        # One head: the first act_dim outputs are the mean, the rest the log std.
        self.actor = mlp(in_dim, config.hidden_sizes, 2 * act_dim).to(device)
        self.critics = torch.nn.ModuleList(
            [mlp(in_dim + act_dim, config.hidden_sizes, reward_dim) for _ in range(2)]
        ).to(device)
        self.critics_target = copy.deepcopy(self.critics)
        self.log_alpha = torch.tensor(
            math.log(config.init_alpha), device=device, requires_grad=True
        )
        self.target_entropy = (
            -float(act_dim) if config.target_entropy is None else config.target_entropy
        )
        self.actor_optim = torch.optim.Adam(self.actor.parameters(), lr=config.actor_lr)
        self.critic_optim = torch.optim.Adam(self.critics.parameters(), lr=config.critic_lr)
        self.alpha_optim = torch.optim.Adam([self.log_alpha], lr=config.alpha_lr)
        self._policy = SquashedGaussianActor(encoder, self.actor, config.log_std_bounds)

    @property
    def normalizer(self) -> GoalInputNormalizer:
        return self.encoder.normalizer

    def policy(self) -> SquashedGaussianActor:
        return self._policy

    @property
    def alpha(self) -> float:
        return float(self.log_alpha.exp().item())

    def _distribution(self, inputs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The actor's (mean, log std) in fp32, its forward under the update's autocast."""
        with self.autocast():
            mean, log_std = self._policy.distribution(inputs)
        return mean.float(), log_std.float()

    def update(self, batch: TransitionBatch) -> dict[str, float]:
        cfg = self.config
        b = self.encoder.encode_batch(batch)
        inputs, next_inputs = b.inputs, b.next_inputs
        action = self.actions.to_unit(b.action)
        alpha = self.log_alpha.detach().exp()

        with torch.no_grad():
            next_u, next_logp = squashed_sample(*self._distribution(next_inputs))
            next_sa = torch.cat([next_inputs, next_u], -1)
            with self.autocast():
                next_q1, next_q2 = self.critics_target[0](next_sa), self.critics_target[1](next_sa)
            next_q = torch.min(next_q1.float(), next_q2.float())
            soft_next = next_q - alpha * next_logp
            target = td_target(b.reward, b.discount, soft_next, self.target_bounds)
        sa = torch.cat([inputs, action], -1)
        with self.autocast():
            q1, q2 = self.critics[0](sa).float(), self.critics[1](sa).float()
        critic_loss, td_error = twin_critic_loss(q1, q2, target, b.weight)
        if td_error is not None:
            self.td_error = td_error
        optimizer_step(
            critic_loss, self.critic_optim, list(self.critics.parameters()), self.grad_hook
        )

        u, logp = squashed_sample(*self._distribution(inputs))
        pi_sa = torch.cat([inputs, u], -1)
        with self.autocast():
            q_pi = torch.min(self.critics[0](pi_sa).float(), self.critics[1](pi_sa).float())
        actor_loss = (alpha * logp - q_pi).mean() + cfg.action_l2 * u.pow(2).mean()
        optimizer_step(actor_loss, self.actor_optim, list(self.actor.parameters()), self.grad_hook)

        # Temperature: raise alpha when entropy (-log pi) falls below the target, lower it above.
        alpha_loss = -(self.log_alpha * (logp.detach() + self.target_entropy)).mean()
        optimizer_step(alpha_loss, self.alpha_optim, [self.log_alpha], self.grad_hook)
        soft_update(self.critics_target, self.critics, cfg.tau)
        return {
            "critic_loss": critic_loss.item(),
            "actor_loss": actor_loss.item(),
            "q_mean": q1.detach().mean().item(),
            "alpha": self.alpha,
            "entropy": -logp.detach().mean().item(),
        }

    def update_targets(self) -> None:
        """No-op: critic targets follow every gradient step inside `update()` (see module)."""

    def state_dict(self) -> dict[str, Any]:
        return {**gather_state(self, STATE), "log_alpha": self.log_alpha.detach().clone()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        scatter_state(self, state, STATE)
        with torch.no_grad():
            self.log_alpha.copy_(torch.as_tensor(state["log_alpha"]))

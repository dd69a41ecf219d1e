"""SAC (Haarnoja et al. 2018, with automatic temperature) over UVFA inputs.

A tanh-squashed Gaussian actor, twin critics with the soft target
`r + discount * (min Q'(s', a') - alpha log pi(a'|s'))`, and alpha tuned so the
policy's entropy stays near `target_entropy`. Normaliser, target clipping and action L2 are the
same options as DDPG's; exploration is the stochastic policy itself, evaluation its mean.

Critic targets are soft-updated inside `update()` after every gradient step (tau small), as SAC
is usually run: the soft target is only consistent when the target critics trail the online
ones by a fixed number of gradient steps, not by a cycle whose length the trainer picks. There
is no actor target, and the trainer has no targets to move (`targets` is None).
"""

from __future__ import annotations

import math
from typing import Any, ClassVar, Literal

import torch
import torch.nn.functional as F

from hindsight.algos.actors import SquashedGaussianActor
from hindsight.algos.common import TwinCritics, adam, mlp, optimizer_step
from hindsight.algos.encoder import EncodedBatch
from hindsight.algos.kinds import CAPABILITIES, Capability
from hindsight.algos.learner import LearnerSetup, NetworkLearner, RecordsTDErrors, SoftTargets
from hindsight.algos.losses import td_target, twin_critic_loss
from hindsight.config import SACConfig
from hindsight.types import TransitionBatch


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


class SAC(NetworkLearner[SACConfig, SquashedGaussianActor], RecordsTDErrors):
    kind: ClassVar[Literal["off_policy"]] = "off_policy"
    capabilities: ClassVar[frozenset[Capability]] = CAPABILITIES["sac"]
    STATE = ("actor", "critics", "critics_target", "actor_optim", "critic_optim", "alpha_optim")
    """Saved by name, then the encoder as "normalizer" and `log_alpha`."""
    targets = None
    """None: the critic targets follow every gradient step inside `update` (module docstring)."""

    def __init__(self, config: SACConfig, setup: LearnerSetup) -> None:
        act_dim = setup.box_action_dim("SAC")
        super().__init__(config, setup)
        hidden, device = config.hidden_sizes, setup.device
        # One head: the first act_dim outputs are the mean, the rest the log std.
        self.actor = mlp(setup.in_dim, hidden, 2 * act_dim).to(device)
        self.critics = TwinCritics(setup.in_dim + act_dim, hidden, setup.reward_dim).to(device)
        self.soft_targets = SoftTargets(config.tau)
        self.critics_target = self.soft_targets.follow(self.critics)
        self.log_alpha = torch.tensor(
            math.log(config.init_alpha), device=device, requires_grad=True
        )
        self.target_entropy = (
            -float(act_dim) if config.target_entropy is None else config.target_entropy
        )
        self.actor_optim = adam(self.actor.parameters(), lr=config.actor_lr)
        self.critic_optim = adam(self.critics.parameters(), lr=config.critic_lr)
        self.alpha_optim = adam([self.log_alpha], lr=config.alpha_lr)
        self._policy = SquashedGaussianActor(setup.encoder, self.actor, config.log_std_bounds)

    @property
    def alpha(self) -> float:
        return float(self.log_alpha.exp().item())

    def _distribution(self, inputs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The actor's (mean, log std) in fp32, its forward under the update's autocast."""
        with self.autocast():
            mean, log_std = self._policy.distribution(inputs)
        return mean.float(), log_std.float()

    def update(self, batch: TransitionBatch) -> dict[str, float]:
        b = self.encoder.encode_batch(batch)
        alpha = self.log_alpha.detach().exp()
        target = self._target(b, alpha)
        q1, q2 = self.critics.values(b.inputs, self.actions.to_unit(b.action), self.autocast)
        critic_loss, td_error = twin_critic_loss(q1, q2, target, b.weight)
        self.keep_td_errors(td_error)
        optimizer_step(
            critic_loss, self.critic_optim, list(self.critics.parameters()), self.grad_hook
        )
        u, logp = squashed_sample(*self._distribution(b.inputs))
        q_pi = self.critics.smaller(b.inputs, u, self.autocast)
        actor_loss = (alpha * logp - q_pi).mean() + self.config.action_l2 * u.pow(2).mean()
        optimizer_step(actor_loss, self.actor_optim, list(self.actor.parameters()), self.grad_hook)
        # Temperature: raise alpha when entropy (-log pi) falls below the target, lower it above.
        alpha_loss = -(self.log_alpha * (logp.detach() + self.target_entropy)).mean()
        optimizer_step(alpha_loss, self.alpha_optim, [self.log_alpha], self.grad_hook)
        self.soft_targets.update()
        return {
            "critic_loss": critic_loss.item(),
            "actor_loss": actor_loss.item(),
            "q_mean": q1.detach().mean().item(),
            "alpha": self.alpha,
            "entropy": -logp.detach().mean().item(),
        }

    @torch.no_grad()
    def _target(self, b: EncodedBatch, alpha: torch.Tensor) -> torch.Tensor:
        """The soft target r + discount * (min Q'(s', a') - alpha log pi(a'|s')), a' ~ pi."""
        next_u, next_logp = squashed_sample(*self._distribution(b.next_inputs))
        next_q = self.critics_target.smaller(b.next_inputs, next_u, self.autocast)
        return td_target(b.reward, b.discount, next_q - alpha * next_logp, self.target_bounds)

    def state_dict(self) -> dict[str, Any]:
        return {**super().state_dict(), "log_alpha": self.log_alpha.detach().clone()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        with torch.no_grad():
            self.log_alpha.copy_(torch.as_tensor(state["log_alpha"]))

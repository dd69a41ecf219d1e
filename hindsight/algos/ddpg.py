"""DDPG as the HER paper and openai-baselines run it (SPEC section 2).

Actor  pi(o || g) = tanh(net(o || g)) in [-1, 1] units;  critic Q(o || g, a_scaled), with
actions seen by the critic rescaled to [-1, 1]. Targets come from soft-updated copies that
the trainer updates once per cycle (`update_targets`), not after every gradient step.
"""

from __future__ import annotations

import copy
from typing import Any

import torch
import torch.nn.functional as F

from hindsight.algos.actors import NoisyTanhActor, TanhActor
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
    weighted_td_loss,
)
from hindsight.algos.encoder import ActionScale, GoalInputNormalizer, InputEncoder
from hindsight.algos.noisy import NoisyMLP
from hindsight.config import DDPGConfig
from hindsight.types import GoalEnvInfo, TransitionBatch

STATE = ("actor", "critic", "actor_target", "critic_target", "actor_optim", "critic_optim")
"""Saved by name; the encoder (normaliser, and a GRU's weights) is saved as "normalizer"."""


class DDPG(RecordsTDErrors):
    def __init__(
        self,
        config: DDPGConfig,
        env_info: GoalEnvInfo,
        encoder: InputEncoder,
        target_bounds: tuple[float, float] | None = None,
        grad_hook: GradientHook = no_gradient_sync,
        reward_dim: int = 1,
        precision: str = "fp32",
        actor: NoisyMLP | None = None,
    ) -> None:
        """`actor`: a noisy actor network (exploration.kind=noisy) instead of the plain MLP."""
        if env_info.discrete_actions is not None:
            raise ValueError("DDPG needs a continuous (Box) action space; use --algo dqn")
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
        ln = config.layer_norm
        self.actor: torch.nn.Module = (actor or mlp(in_dim, config.hidden_sizes, act_dim, ln)).to(
            device
        )
        self.critic = mlp(in_dim + act_dim, config.hidden_sizes, reward_dim, ln).to(device)
        self.actor_target = copy.deepcopy(self.actor).eval()  # eval: a noisy actor's is noise-free
        self.critic_target = copy.deepcopy(self.critic)
        self.actor_optim = torch.optim.Adam(self.actor.parameters(), lr=config.actor_lr)
        # A recurrent encoder's GRU learns from the critic's loss (algos.recurrent).
        self.critic_params = [*self.critic.parameters(), *encoder.parameters()]
        self.critic_optim = torch.optim.Adam(self.critic_params, lr=config.critic_lr)
        self._policy = (
            NoisyTanhActor(encoder, self.actor)
            if actor is not None
            else TanhActor(encoder, self.actor)
        )

    @property
    def normalizer(self) -> GoalInputNormalizer:
        return self.encoder.normalizer

    def policy(self) -> TanhActor:
        return self._policy

    def update(self, batch: TransitionBatch) -> dict[str, float]:
        cfg = self.config
        b = self.encoder.encode_batch(batch)
        action = self.actions.to_unit(b.action)
        with torch.no_grad():
            with self.autocast():
                next_action = torch.tanh(self.actor_target(b.next_inputs))
                next_q = self.critic_target(torch.cat([b.next_inputs, next_action], -1))
            target = td_target(b.reward, b.discount, next_q.float(), self.target_bounds)
        with self.autocast():
            q = self.critic(torch.cat([b.inputs, action], -1)).float()
        if b.weight is None:
            critic_loss = F.mse_loss(q, target)
        else:
            critic_loss, self.td_error = weighted_td_loss(q, target, b.weight)
        optimizer_step(critic_loss, self.critic_optim, self.critic_params, self.grad_hook)

        inputs = b.inputs.detach()  # the actor's loss never trains the encoder
        with self.autocast():
            pi = torch.tanh(self.actor(inputs)).float()
            q_pi = self.critic(torch.cat([inputs, pi], -1)).float()
        actor_loss = -q_pi.mean() + cfg.action_l2 * pi.pow(2).mean()
        optimizer_step(actor_loss, self.actor_optim, list(self.actor.parameters()), self.grad_hook)
        return {
            "critic_loss": critic_loss.item(),
            "actor_loss": actor_loss.item(),
            "q_mean": q.detach().mean().item(),
        }

    def update_targets(self) -> None:
        soft_update(self.actor_target, self.actor, self.config.tau)
        soft_update(self.critic_target, self.critic, self.config.tau)
        self.encoder.update_target(self.config.tau)

    def state_dict(self) -> dict[str, Any]:
        return {**gather_state(self, STATE), "normalizer": self.encoder.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        scatter_state(self, state, STATE)
        self.encoder.load_state_dict(state["normalizer"])

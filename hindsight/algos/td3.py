"""TD3 (Fujimoto et al. 2018) over UVFA inputs, with the HER recipe's options.

Twin critics (the target takes the smaller of the two), target policy smoothing (clipped
Gaussian noise on the target action) and delayed actor updates. Normaliser, target clipping,
action L2 and exploration noise are the same as DDPG's.

Targets are soft-updated inside `update()` after each delayed actor step, as in the TD3 paper:
the delay is counted in gradient steps, so tying the target update to the same counter keeps
the two in step whatever the trainer's cycle length. `update_targets()` is therefore a no-op.
"""

from __future__ import annotations

import copy
from typing import Any

import torch

from hindsight.algos.actors import TanhActor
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
from hindsight.config import TD3Config
from hindsight.types import GoalEnvInfo, TransitionBatch

STATE = ("actor", "critics", "actor_target", "critics_target", "actor_optim", "critic_optim")
"""Saved by name; the encoder (normaliser, and a GRU's weights) is saved as "normalizer"."""


class TD3(RecordsTDErrors):
    def __init__(
        self,
        config: TD3Config,
        env_info: GoalEnvInfo,
        encoder: InputEncoder,
        target_bounds: tuple[float, float] | None = None,
        grad_hook: GradientHook = no_gradient_sync,
        reward_dim: int = 1,
        precision: str = "fp32",
    ) -> None:
        if env_info.discrete_actions is not None:
            raise ValueError("TD3 needs a continuous (Box) action space; use --algo dqn")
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
        self.actor = mlp(in_dim, config.hidden_sizes, act_dim).to(device)
        self.critics = torch.nn.ModuleList(
            [mlp(in_dim + act_dim, config.hidden_sizes, reward_dim) for _ in range(2)]
        ).to(device)
        self.actor_target = copy.deepcopy(self.actor)
        self.critics_target = copy.deepcopy(self.critics)
        self.actor_optim = torch.optim.Adam(self.actor.parameters(), lr=config.actor_lr)
        # A recurrent encoder's GRU learns from the critics' loss (algos.recurrent).
        self.critic_params = [*self.critics.parameters(), *encoder.parameters()]
        self.critic_optim = torch.optim.Adam(self.critic_params, lr=config.critic_lr)
        self.steps = 0
        """Critic gradient steps so far; the actor and targets move every `policy_delay`."""
        self._last_actor_loss = 0.0
        self._policy = TanhActor(encoder, self.actor)

    @property
    def normalizer(self) -> GoalInputNormalizer:
        return self.encoder.normalizer

    def policy(self) -> TanhActor:
        return self._policy

    def update(self, batch: TransitionBatch) -> dict[str, float]:
        cfg = self.config
        b = self.encoder.encode_batch(batch)
        inputs, next_inputs = b.inputs, b.next_inputs
        action = self.actions.to_unit(b.action)

        with torch.no_grad():
            # Target policy smoothing: value a small neighbourhood of the target action.
            with self.autocast():
                next_action = torch.tanh(self.actor_target(next_inputs)).float()
            noise = torch.randn_like(next_action) * cfg.target_noise
            noise = noise.clamp(-cfg.target_noise_clip, cfg.target_noise_clip)
            next_action = (next_action + noise).clamp(-1.0, 1.0)
            next_sa = torch.cat([next_inputs, next_action], -1)
            with self.autocast():
                next_q1, next_q2 = self.critics_target[0](next_sa), self.critics_target[1](next_sa)
            next_q = torch.min(next_q1.float(), next_q2.float())
            target = td_target(b.reward, b.discount, next_q, self.target_bounds)
        sa = torch.cat([inputs, action], -1)
        with self.autocast():
            q1, q2 = self.critics[0](sa).float(), self.critics[1](sa).float()
        critic_loss, td_error = twin_critic_loss(q1, q2, target, b.weight)
        if td_error is not None:
            self.td_error = td_error
        optimizer_step(critic_loss, self.critic_optim, self.critic_params, self.grad_hook)
        self.steps += 1

        if self.steps % cfg.policy_delay == 0:
            inputs = inputs.detach()  # the actor's loss never trains the encoder
            with self.autocast():
                pi = torch.tanh(self.actor(inputs)).float()
                q_pi = self.critics[0](torch.cat([inputs, pi], -1)).float()
            actor_loss = -q_pi.mean() + cfg.action_l2 * pi.pow(2).mean()
            optimizer_step(
                actor_loss, self.actor_optim, list(self.actor.parameters()), self.grad_hook
            )
            self._last_actor_loss = actor_loss.item()
            soft_update(self.actor_target, self.actor, cfg.tau)
            soft_update(self.critics_target, self.critics, cfg.tau)
            self.encoder.update_target(cfg.tau)
        return {
            "critic_loss": critic_loss.item(),
            "actor_loss": self._last_actor_loss,
            "q_mean": q1.detach().mean().item(),
        }

    def update_targets(self) -> None:
        """No-op: targets follow the delayed actor steps inside `update()` (module docstring)."""

    def state_dict(self) -> dict[str, Any]:
        state = gather_state(self, STATE)
        return {**state, "normalizer": self.encoder.state_dict(), "steps": self.steps}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        scatter_state(self, state, STATE)
        self.encoder.load_state_dict(state["normalizer"])
        self.steps = int(state["steps"])

"""TD3 (Fujimoto et al. 2018) over UVFA inputs, with the HER recipe's options.

Twin critics (the target takes the smaller of the two), target policy smoothing (clipped
Gaussian noise on the target action) and delayed actor updates. Normaliser, target clipping,
action L2 and exploration noise are the same as DDPG's.

Targets are soft-updated inside `update()` after each delayed actor step, as in the TD3 paper:
the delay is counted in gradient steps, so tying the target update to the same counter keeps
the two in step whatever the trainer's cycle length, so the trainer has no targets to move
(`targets` is None).
"""

from __future__ import annotations

from typing import Any, ClassVar, Literal

import torch

from hindsight.algos.actors import TanhActor
from hindsight.algos.common import TwinCritics, adam, mlp, optimizer_step
from hindsight.algos.encoder import EncodedBatch
from hindsight.algos.kinds import CAPABILITIES, Capability
from hindsight.algos.learner import (
    LearnerSetup,
    NetworkLearner,
    RecordsTDErrors,
    SoftTargets,
    critic_training,
)
from hindsight.algos.losses import tanh_actor_loss, td_target, twin_critic_loss
from hindsight.config import TD3Config
from hindsight.types import TransitionBatch


class TD3(NetworkLearner[TD3Config, TanhActor], RecordsTDErrors):
    kind: ClassVar[Literal["off_policy"]] = "off_policy"
    capabilities: ClassVar[frozenset[Capability]] = CAPABILITIES["td3"]
    STATE = ("actor", "critics", "actor_target", "critics_target", "actor_optim", "critic_optim")
    """Saved by name, then the encoder (normaliser, a GRU's weights) as "normalizer" and
    `steps`."""
    targets = None
    """None: the targets follow the delayed actor steps inside `update` (module docstring)."""

    def __init__(self, config: TD3Config, setup: LearnerSetup) -> None:
        act_dim = setup.box_action_dim("TD3")
        super().__init__(config, setup)
        hidden, device, encoder = config.hidden_sizes, setup.device, setup.encoder
        self.actor = mlp(setup.in_dim, hidden, act_dim).to(device)
        self.critics = TwinCritics(setup.in_dim + act_dim, hidden, setup.reward_dim).to(device)
        self.soft_targets = SoftTargets(config.tau, encoder.target_pairs())
        self.actor_target = self.soft_targets.follow(self.actor)
        self.critics_target = self.soft_targets.follow(self.critics)
        self.actor_optim = adam(self.actor.parameters(), lr=config.actor_lr)
        self.critic_params, self.critic_optim = critic_training(
            self.critics, encoder, config.critic_lr
        )
        self.steps = 0
        """Critic gradient steps so far; the actor and targets move every `policy_delay`."""
        self._last_actor_loss = 0.0
        self._policy = TanhActor(encoder, self.actor)

    def update(self, batch: TransitionBatch) -> dict[str, float]:
        b = self.encoder.encode_batch(batch)
        target = self._target(b)
        q1, q2 = self.critics.values(b.inputs, self.actions.to_unit(b.action), self.autocast)
        critic_loss, td_error = twin_critic_loss(q1, q2, target, b.weight)
        self.keep_td_errors(td_error)
        optimizer_step(critic_loss, self.critic_optim, self.critic_params, self.grad_hook)
        self.steps += 1
        if self.steps % self.config.policy_delay == 0:
            actor_loss = tanh_actor_loss(
                self.actor, self.critics[0], b.inputs, self.config.action_l2, self.autocast
            )
            optimizer_step(
                actor_loss, self.actor_optim, list(self.actor.parameters()), self.grad_hook
            )
            self._last_actor_loss = actor_loss.item()
            self.soft_targets.update()
        return {
            "critic_loss": critic_loss.item(),
            "actor_loss": self._last_actor_loss,
            "q_mean": q1.detach().mean().item(),
        }

    @torch.no_grad()
    def _target(self, b: EncodedBatch) -> torch.Tensor:
        """r + discount * min Q'(s', a' + clipped noise): target policy smoothing values a
        small neighbourhood of the target action."""
        cfg = self.config
        with self.autocast():
            next_action = torch.tanh(self.actor_target(b.next_inputs)).float()
        noise = torch.randn_like(next_action) * cfg.target_noise
        noise = noise.clamp(-cfg.target_noise_clip, cfg.target_noise_clip)
        next_action = (next_action + noise).clamp(-1.0, 1.0)
        next_q = self.critics_target.smaller(b.next_inputs, next_action, self.autocast)
        return td_target(b.reward, b.discount, next_q, self.target_bounds)

    def state_dict(self) -> dict[str, Any]:
        return {**super().state_dict(), "steps": self.steps}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        self.steps = int(state["steps"])

"""DDPG as the HER paper and openai-baselines run it.

Actor  pi(o || g) = tanh(net(o || g)) in [-1, 1] units;  critic Q(o || g, a_scaled), with
actions seen by the critic rescaled to [-1, 1]. Targets come from soft-updated copies that
the trainer moves once per cycle (`targets`), not after every gradient step.

With `critics` = N > 1 the critic is REDQ's ensemble (Chen et al. 2021, `algos.ensemble`): the
TD target takes the min over `critic_subset` target critics drawn at random for each update,
every member regresses on that one target, and the actor climbs the members' mean Q.
"""

from __future__ import annotations

from typing import ClassVar, Literal

import torch

from hindsight.algos.actors import NoisyTanhActor, TanhActor
from hindsight.algos.common import adam, mlp, optimizer_step
from hindsight.algos.ensemble import CriticEnsemble
from hindsight.algos.kinds import CAPABILITIES, Capability
from hindsight.algos.learner import (
    LearnerSetup,
    NetworkLearner,
    RecordsTDErrors,
    SoftTargets,
    critic_training,
)
from hindsight.algos.losses import ensemble_td_loss, tanh_actor_loss, td_loss, td_target
from hindsight.algos.noisy import NoisyMLP
from hindsight.config import DDPGConfig
from hindsight.types import TransitionBatch


class DDPG(NetworkLearner[DDPGConfig, TanhActor], RecordsTDErrors):
    kind: ClassVar[Literal["off_policy"]] = "off_policy"
    capabilities: ClassVar[frozenset[Capability]] = CAPABILITIES["ddpg"]
    STATE = ("actor", "critic", "actor_target", "critic_target", "actor_optim", "critic_optim")
    """Saved by name; the encoder (normaliser, and a GRU's weights) is saved as "normalizer"."""

    def __init__(
        self, config: DDPGConfig, setup: LearnerSetup, actor: NoisyMLP | None = None
    ) -> None:
        """`actor`: a noisy actor network (exploration.kind=noisy) instead of the plain MLP."""
        act_dim = setup.box_action_dim("DDPG")
        super().__init__(config, setup)
        hidden, ln, device = config.hidden_sizes, config.layer_norm, setup.device
        in_dim, encoder = setup.in_dim, setup.encoder
        self.actor = (actor or mlp(in_dim, hidden, act_dim, ln)).to(device)
        critic_dims = (in_dim + act_dim, hidden, setup.reward_dim)
        self.critic: CriticEnsemble | torch.nn.Sequential = (
            mlp(*critic_dims, ln)
            if config.critics == 1
            else CriticEnsemble(config.critics, *critic_dims, ln)
        ).to(device)
        self.targets = SoftTargets(config.tau, encoder.target_pairs())
        """Moved by the trainer, once per cycle as in the paper (target_update_interval)."""
        self.actor_target = self.targets.follow(self.actor).eval()  # a noisy one is noise-free
        self.critic_target = self.targets.follow(self.critic)
        self.actor_optim = adam(self.actor.parameters(), lr=config.actor_lr)
        self.critic_params, self.critic_optim = critic_training(
            self.critic, encoder, config.critic_lr
        )
        self._policy = (
            TanhActor(encoder, self.actor) if actor is None else NoisyTanhActor(encoder, actor)
        )

    def update(self, batch: TransitionBatch) -> dict[str, float]:
        b = self.encoder.encode_batch(batch)
        action = self.actions.to_unit(b.action)
        with torch.no_grad():
            with self.autocast():
                next_action = torch.tanh(self.actor_target(b.next_inputs))
                next_q = self._target_q(torch.cat([b.next_inputs, next_action], -1))
            target = td_target(b.reward, b.discount, next_q.float(), self.target_bounds)
        with self.autocast():
            q = self.critic(torch.cat([b.inputs, action], -1)).float()
        loss = ensemble_td_loss if isinstance(self.critic, CriticEnsemble) else td_loss
        critic_loss, td_error = loss(q, target, b.weight)
        self.keep_td_errors(td_error)
        optimizer_step(critic_loss, self.critic_optim, self.critic_params, self.grad_hook)
        actor_q = self.critic.mean if isinstance(self.critic, CriticEnsemble) else self.critic
        actor_loss = tanh_actor_loss(
            self.actor, actor_q, b.inputs, self.config.action_l2, self.autocast
        )
        optimizer_step(actor_loss, self.actor_optim, list(self.actor.parameters()), self.grad_hook)
        return {
            "critic_loss": critic_loss.item(),
            "actor_loss": actor_loss.item(),
            "q_mean": q.detach().mean().item(),
        }

    def _target_q(self, next_inputs: torch.Tensor) -> torch.Tensor:
        """Q'(s', a') [B, D] of the target critic; of an ensemble, the min over a random
        subset of `critic_subset` of its members."""
        if isinstance(self.critic_target, CriticEnsemble):
            return self.critic_target.subset_min(next_inputs, self.config.critic_subset)
        return self.critic_target(next_inputs)

"""Double DQN over UVFA inputs, Q(o || g, .), for discrete actions (SPEC section 2).

The paper's bit-flipping learner (section 3.1, appendix A): one Q network and a target copy
that the trainer moves once per cycle (`update_targets`). Exploration (epsilon-greedy with its
step clock) lives in `hindsight.exploration`, not here. Actions travel as float rows [B, 1]
holding the action index, like every other learner's [B, action_dim].
"""

from __future__ import annotations

import copy
from typing import Any

import torch
import torch.nn.functional as F

from hindsight.algos.actors import GreedyQActor
from hindsight.algos.common import (
    GradientHook,
    gather_state,
    mlp,
    no_gradient_sync,
    optimizer_step,
    scatter_state,
    soft_update,
    td_target,
)
from hindsight.algos.encoder import GoalInputNormalizer, InputEncoder
from hindsight.config import DQNConfig
from hindsight.types import GoalEnvInfo, TransitionBatch

STATE = ("q", "q_target", "optim", "normalizer")


class DQN:
    def __init__(
        self,
        config: DQNConfig,
        env_info: GoalEnvInfo,
        encoder: InputEncoder,
        target_bounds: tuple[float, float] | None = None,
        grad_hook: GradientHook = no_gradient_sync,
    ) -> None:
        if env_info.discrete_actions is None:
            raise ValueError(
                "DQN needs a Discrete action space; for a Box action space use --algo ddpg"
            )
        self.config = config
        self.encoder = encoder
        self.target_bounds = target_bounds
        self.grad_hook = grad_hook
        self.num_actions = env_info.discrete_actions
        self.q = mlp(encoder.out_dim, config.hidden_sizes, self.num_actions).to(encoder.device)
        self.q_target = copy.deepcopy(self.q)
        self.optim = torch.optim.Adam(self.q.parameters(), lr=config.lr)
        self._policy = GreedyQActor(encoder, self.q, self.num_actions)

    @property
    def normalizer(self) -> GoalInputNormalizer:
        return self.encoder.normalizer

    def policy(self) -> GreedyQActor:
        return self._policy

    def update(self, batch: TransitionBatch) -> dict[str, float]:
        cfg = self.config
        b = self.encoder.encode_batch(batch)
        action = b.action[:, :1].long()
        with torch.no_grad():
            next_q_target = self.q_target(b.next_inputs)
            if cfg.double:
                # van Hasselt et al. 2016: decoupling selection from evaluation curbs the
                # overestimation that max over a noisy target brings.
                next_action = self.q(b.next_inputs).argmax(-1, keepdim=True)
                next_q = next_q_target.gather(-1, next_action)
            else:
                next_q = next_q_target.max(-1, keepdim=True).values
            target = td_target(b.reward, b.discount, next_q, self.target_bounds)
        q = self.q(b.inputs).gather(-1, action)
        loss_fn = F.smooth_l1_loss if cfg.loss == "huber" else F.mse_loss
        loss = loss_fn(q, target)
        optimizer_step(loss, self.optim, list(self.q.parameters()), self.grad_hook)
        return {"q_loss": loss.item(), "q_mean": q.detach().mean().item()}

    def update_targets(self) -> None:
        soft_update(self.q_target, self.q, self.config.tau)

    def state_dict(self) -> dict[str, Any]:
        return gather_state(self, STATE)

    def load_state_dict(self, state: dict[str, Any]) -> None:
        scatter_state(self, state, STATE)

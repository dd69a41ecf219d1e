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
    RecordsTDErrors,
    gather_state,
    mlp,
    no_gradient_sync,
    optimizer_step,
    scatter_state,
    soft_update,
    td_target,
    weighted_td_loss,
)
from hindsight.algos.encoder import GoalInputNormalizer, InputEncoder
from hindsight.config import DQNConfig
from hindsight.types import GoalEnvInfo, TransitionBatch

STATE = ("q", "q_target", "optim", "normalizer")


class DQN(RecordsTDErrors):
    def __init__(
        self,
        config: DQNConfig,
        env_info: GoalEnvInfo,
        encoder: InputEncoder,
        target_bounds: tuple[float, float] | None = None,
        grad_hook: GradientHook = no_gradient_sync,
        reward_dim: int = 1,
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
        self.reward_dim = reward_dim
        """Q has one output per (action, reward dimension); actions are ranked by the mean."""
        out_dim = self.num_actions * reward_dim
        self.q = mlp(encoder.out_dim, config.hidden_sizes, out_dim).to(encoder.device)
        self.q_target = copy.deepcopy(self.q)
        self.optim = torch.optim.Adam(self.q.parameters(), lr=config.lr)
        self._policy = GreedyQActor(encoder, self.q, self.num_actions, reward_dim)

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
            next_q_target = self._values(self.q_target, b.next_inputs)  # [N, A, D]
            # Double DQN (van Hasselt et al. 2016): decoupling selection from evaluation
            # curbs the overestimation that max over a noisy target brings.
            chooser = self._values(self.q, b.next_inputs) if cfg.double else next_q_target
            next_action = chooser.mean(-1).argmax(-1)
            next_q = self._pick(next_q_target, next_action)
            target = td_target(b.reward, b.discount, next_q, self.target_bounds)
        q = self._pick(self._values(self.q, b.inputs), action[:, 0])
        if b.weight is None:
            loss_fn = F.smooth_l1_loss if cfg.loss == "huber" else F.mse_loss
            loss = loss_fn(q, target)
        else:
            loss, self.td_error = weighted_td_loss(q, target, b.weight, cfg.loss == "huber")
        optimizer_step(loss, self.optim, list(self.q.parameters()), self.grad_hook)
        return {"q_loss": loss.item(), "q_mean": q.detach().mean().item()}

    def _values(self, net: torch.nn.Module, inputs: torch.Tensor) -> torch.Tensor:
        """Q values [N, num_actions, reward_dim]."""
        return net(inputs).view(inputs.shape[0], self.num_actions, self.reward_dim)

    @staticmethod
    def _pick(values: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """values[n, action[n]] -> [N, reward_dim]."""
        index = action.view(-1, 1, 1).expand(-1, 1, values.shape[-1])
        return values.gather(1, index).squeeze(1)

    def update_targets(self) -> None:
        soft_update(self.q_target, self.q, self.config.tau)

    def state_dict(self) -> dict[str, Any]:
        return gather_state(self, STATE)

    def load_state_dict(self, state: dict[str, Any]) -> None:
        scatter_state(self, state, STATE)

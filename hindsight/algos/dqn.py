"""Double DQN over UVFA inputs, Q(o || g, .), for discrete actions.

The paper's bit-flipping learner (section 3.1, appendix A): one Q network and a target copy
that the trainer moves once per cycle (`targets`). Exploration (epsilon-greedy with its
step clock) lives in `hindsight.algos.exploration`, not here. Actions travel as float rows [B, 1]
holding the action index, like every other learner's [B, action_dim].
"""

from __future__ import annotations

from typing import ClassVar, Literal

import torch

from hindsight.algos.actors import GreedyQActor
from hindsight.algos.common import adam, mlp, optimizer_step
from hindsight.algos.kinds import CAPABILITIES, Capability
from hindsight.algos.learner import LearnerSetup, NetworkLearner, RecordsTDErrors, SoftTargets
from hindsight.algos.losses import td_loss, td_target
from hindsight.config import DQNConfig
from hindsight.types import TransitionBatch


class DQN(NetworkLearner[DQNConfig, GreedyQActor], RecordsTDErrors):
    kind: ClassVar[Literal["off_policy"]] = "off_policy"
    capabilities: ClassVar[frozenset[Capability]] = CAPABILITIES["dqn"]
    STATE = ("q", "q_target", "optim")
    """Saved by name, then the encoder as "normalizer"."""

    def __init__(self, config: DQNConfig, setup: LearnerSetup) -> None:
        num_actions = setup.env_info.discrete_actions
        if num_actions is None:
            raise ValueError(
                "DQN needs a Discrete action space; for a Box action space use --algo ddpg"
            )
        super().__init__(config, setup)
        self.num_actions = num_actions
        self.reward_dim = setup.reward_dim
        """Q has one output per (action, reward dimension); actions are ranked by the mean."""
        out_dim = num_actions * setup.reward_dim
        self.q = mlp(setup.in_dim, config.hidden_sizes, out_dim).to(setup.device)
        self.targets = SoftTargets(config.tau)
        """Moved by the trainer, once per cycle as in the paper (target_update_interval)."""
        self.q_target = self.targets.follow(self.q)
        self.optim = adam(self.q.parameters(), lr=config.lr)
        self._policy = GreedyQActor(setup.encoder, self.q, num_actions, setup.reward_dim)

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
        loss, td_error = td_loss(q, target, b.weight, cfg.loss == "huber")
        self.keep_td_errors(td_error)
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

"""GCSL: goal-conditioned supervised learning (Ghosh et al. 2021, `--algo gcsl`).

Any action a_t taken at s_t is an optimal action for reaching a state the same trajectory
reached later, so relabel (s_t, a_t) with a goal achieved at some t' > t and fit the policy
pi(a | s, g) to it by maximum likelihood. No critic, no reward, no target network.

The HER sampler's `future` goals are exactly these relabels; the update keeps only the
relabeled rows of a minibatch (the others carry the episode's desired goal, which a_t was not
necessarily good for). Discrete actions: logits over actions and cross-entropy, acting by
argmax. Box actions: a deterministic tanh policy and the MSE to a_t in [-1, 1] units (the
maximum likelihood of a fixed-variance Gaussian).
"""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
import torch
import torch.nn.functional as F

from hindsight.algos.actors import GreedyQActor, TanhActor
from hindsight.algos.common import adam, mlp, optimizer_step
from hindsight.algos.kinds import CAPABILITIES, Capability
from hindsight.algos.learner import LearnerSetup, NetworkLearner
from hindsight.config import GCSLConfig
from hindsight.types import TransitionBatch


def relabeled_targets(batch: TransitionBatch) -> np.ndarray:
    """The rows GCSL fits: those whose goal was achieved later in the same episode."""
    return np.flatnonzero(batch.relabeled)


class GCSL(NetworkLearner[GCSLConfig, GreedyQActor | TanhActor]):
    kind: ClassVar[Literal["off_policy"]] = "off_policy"
    capabilities: ClassVar[frozenset[Capability]] = CAPABILITIES["gcsl"]
    STATE = ("net", "optim")
    ENCODER_KEY = "encoder"
    targets = None
    """None: supervised, GCSL has no target networks."""

    def __init__(self, config: GCSLConfig, setup: LearnerSetup) -> None:
        super().__init__(config, setup)
        self.discrete = setup.env_info.discrete_actions
        out_dim = self.discrete if self.discrete is not None else setup.env_info.action_dim
        self.net = mlp(setup.in_dim, config.hidden_sizes, out_dim).to(setup.device)
        self.optim = adam(self.net.parameters(), lr=config.lr)
        self._policy = (
            GreedyQActor(setup.encoder, self.net, self.discrete)
            if self.discrete is not None
            else TanhActor(setup.encoder, self.net)
        )

    def update(self, batch: TransitionBatch) -> dict[str, float]:
        rows = relabeled_targets(batch)
        if rows.size == 0:
            return {"policy_loss": 0.0, "fitted_rows": 0.0}
        b = self.encoder.encode_batch(batch)
        index = torch.as_tensor(rows, device=b.inputs.device)
        out = self.net(b.inputs[index])
        if self.discrete is not None:
            loss = F.cross_entropy(out, b.action[index, 0].long())
        else:
            loss = F.mse_loss(torch.tanh(out), self.actions.to_unit(b.action[index]))
        optimizer_step(loss, self.optim, list(self.net.parameters()), self.grad_hook)
        return {"policy_loss": loss.item(), "fitted_rows": float(rows.size)}

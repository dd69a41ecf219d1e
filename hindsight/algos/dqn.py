"""Double DQN over UVFA inputs, Q(o || g, .), for discrete actions (SPEC section 2).

The paper's bit-flipping learner (section 3.1, appendix A): one Q network, a target copy that
the trainer moves once per cycle (`update_targets`), epsilon-greedy exploration. Actions travel
as float rows [B, 1] holding the action index, like every other learner's [B, action_dim].
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from hindsight.algos.common import (
    GradientHook,
    TargetBounds,
    as_tensor,
    batch_tensors,
    gather_state,
    mlp,
    no_gradient_sync,
    optimizer_step,
    polyak_update,
    scatter_state,
    td_target,
)
from hindsight.config import DQNConfig, NormalizerConfig
from hindsight.envs.checks import GoalEnvInfo
from hindsight.replay.normalizer import GoalInputNormalizer
from hindsight.replay.sampler import TransitionBatch

STATE = ("q", "q_target", "optim", "normalizer")


def linear_epsilon(config: DQNConfig, steps: int) -> float:
    """epsilon_start -> epsilon_end linearly over `epsilon_decay_steps` exploring steps."""
    if steps >= config.epsilon_decay_steps:
        return config.epsilon_end
    frac = steps / config.epsilon_decay_steps
    return config.epsilon_start + frac * (config.epsilon_end - config.epsilon_start)


class DQN:
    def __init__(
        self,
        config: DQNConfig,
        env_info: GoalEnvInfo,
        gamma: float,
        normalizer_config: NormalizerConfig | None = None,
        device: str = "cpu",
        grad_hook: GradientHook = no_gradient_sync,
        target_bounds: TargetBounds = None,
    ) -> None:
        if env_info.discrete_actions is None:
            raise ValueError(
                "DQN needs a Discrete action space; for a Box action space use --algo ddpg"
            )
        self.config = config
        self.gamma = gamma
        self.target_bounds = target_bounds
        """TD-target clip from the env's reward range (`common.target_bounds`); None: off."""
        self.num_actions = env_info.discrete_actions
        self.device = torch.device(device)
        self.grad_hook = grad_hook
        self.normalizer = GoalInputNormalizer(
            env_info.obs_dim, env_info.goal_dim, normalizer_config
        )
        in_dim = env_info.obs_dim + env_info.goal_dim
        self.q = mlp(in_dim, config.hidden_sizes, self.num_actions).to(self.device)
        self.q_target = copy.deepcopy(self.q)
        self.optim = torch.optim.Adam(self.q.parameters(), lr=config.lr)
        self.explore_steps = 0
        """Rows acted on with exploration so far: the clock of the epsilon schedule."""

    @property
    def epsilon(self) -> float:
        return linear_epsilon(self.config, self.explore_steps)

    @torch.no_grad()
    def act(
        self, observation: np.ndarray, goal: np.ndarray, explore: bool, rng: np.random.Generator
    ) -> np.ndarray:
        """Action indices as float rows [B, 1]: greedy, or epsilon-greedy with `explore`."""
        inputs = as_tensor(self.normalizer.encode(observation, goal), self.device)
        action = self.q(inputs).argmax(-1).cpu().numpy()
        if explore:
            n = action.shape[0]
            take_random = rng.random(n) < self.epsilon
            action = np.where(take_random, rng.integers(0, self.num_actions, size=n), action)
            self.explore_steps += n
        return action.astype(np.float32).reshape(-1, 1)

    def update(self, batch: TransitionBatch) -> dict[str, float]:
        cfg = self.config
        inputs, next_inputs, action_rows, reward, terminated = batch_tensors(
            self.normalizer, batch, self.device
        )
        action = action_rows[:, :1].long()

        with torch.no_grad():
            next_q_target = self.q_target(next_inputs)
            if cfg.double:
                # van Hasselt et al. 2016: decoupling selection from evaluation curbs the
                # overestimation that max over a noisy target brings.
                next_action = self.q(next_inputs).argmax(-1, keepdim=True)
                next_q = next_q_target.gather(-1, next_action)
            else:
                next_q = next_q_target.max(-1, keepdim=True).values
            target = td_target(reward, terminated, next_q, self.gamma, self.target_bounds)
        q = self.q(inputs).gather(-1, action)
        loss_fn = F.smooth_l1_loss if cfg.loss == "huber" else F.mse_loss
        loss = loss_fn(q, target)
        optimizer_step(loss, self.optim, list(self.q.parameters()), self.grad_hook)
        return {
            "q_loss": loss.item(),
            "q_mean": q.detach().mean().item(),
            "epsilon": self.epsilon,
        }

    def update_targets(self) -> None:
        polyak_update(self.q_target, self.q, self.config.polyak)

    def state_dict(self) -> dict[str, Any]:
        return {**gather_state(self, STATE), "explore_steps": self.explore_steps}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        scatter_state(self, state, STATE)
        self.explore_steps = int(state["explore_steps"])

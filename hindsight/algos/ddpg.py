"""DDPG as the HER paper and openai-baselines run it (SPEC section 2).

Actor  pi(o || g) = center + scale * tanh(net(o || g));  critic Q(o || g, a_scaled), with
actions seen by the critic rescaled to [-1, 1]. Targets come from polyak-averaged copies that
the trainer updates once per cycle (`update_targets`), not after every gradient step.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from hindsight.algos.common import (
    ActionScale,
    GradientHook,
    as_tensor,
    autocast,
    batch_tensors,
    gather_state,
    gaussian_exploration,
    mlp,
    no_gradient_sync,
    optimizer_step,
    polyak_update,
    scatter_state,
    td_target,
)
from hindsight.config import DDPGConfig, NormalizerConfig
from hindsight.envs.checks import GoalEnvInfo
from hindsight.replay.normalizer import GoalInputNormalizer
from hindsight.replay.sampler import TransitionBatch

STATE = (
    "actor",
    "critic",
    "actor_target",
    "critic_target",
    "actor_optim",
    "critic_optim",
    "normalizer",
)


class DDPG:
    def __init__(
        self,
        config: DDPGConfig,
        env_info: GoalEnvInfo,
        gamma: float,
        normalizer_config: NormalizerConfig | None = None,
        device: str = "cpu",
        grad_hook: GradientHook = no_gradient_sync,
        precision: str = "fp32",
    ) -> None:
        if env_info.discrete_actions is not None:
            raise ValueError("DDPG needs a continuous (Box) action space; use --algo dqn")
        self.config = config
        self.gamma = gamma
        self.device = torch.device(device)
        self.grad_hook = grad_hook
        self.precision = precision
        """fp32 or bf16 (autocast forwards); `resolve_precision` checks the hardware first."""
        self.autocast = autocast(precision, self.device)
        self.normalizer = GoalInputNormalizer(
            env_info.obs_dim, env_info.goal_dim, normalizer_config
        )
        self.actions = ActionScale(env_info.action_low, env_info.action_high, self.device)
        in_dim = env_info.obs_dim + env_info.goal_dim
        act_dim = env_info.action_dim
        ln = config.layer_norm
        self.actor = mlp(in_dim, config.hidden_sizes, act_dim, ln).to(self.device)
        self.critic = mlp(in_dim + act_dim, config.hidden_sizes, 1, ln).to(self.device)
        self.actor_target = copy.deepcopy(self.actor)
        self.critic_target = copy.deepcopy(self.critic)
        self.actor_optim = torch.optim.Adam(self.actor.parameters(), lr=config.actor_lr)
        self.critic_optim = torch.optim.Adam(self.critic.parameters(), lr=config.critic_lr)

    @torch.no_grad()
    def act(
        self, observation: np.ndarray, goal: np.ndarray, explore: bool, rng: np.random.Generator
    ) -> np.ndarray:
        """Actions [B, action_dim] in env units; with `explore`, baselines' noise recipe."""
        inputs = as_tensor(self.normalizer.encode(observation, goal), self.device)
        u = torch.tanh(self.actor(inputs)).cpu().numpy()
        if explore:
            u = gaussian_exploration(u, self.config.noise_eps, self.config.random_eps, rng)
        return self.actions.to_env(u)

    def update(self, batch: TransitionBatch) -> dict[str, float]:
        cfg = self.config
        b = batch_tensors(self.normalizer, batch, self.device)
        action = self.actions.to_unit(b.action)
        with torch.no_grad():
            with self.autocast():
                next_action = torch.tanh(self.actor_target(b.next_inputs))
                next_q = self.critic_target(torch.cat([b.next_inputs, next_action], -1))
            target = td_target(b.reward, b.terminated, next_q.float(), self.gamma, cfg.clip_target)
        with self.autocast():
            q = self.critic(torch.cat([b.inputs, action], -1)).float()
        critic_loss = F.mse_loss(q, target)
        critic_params = list(self.critic.parameters())
        optimizer_step(critic_loss, self.critic_optim, critic_params, self.grad_hook)

        with self.autocast():
            pi = torch.tanh(self.actor(b.inputs)).float()
            q_pi = self.critic(torch.cat([b.inputs, pi], -1)).float()
        actor_loss = -q_pi.mean() + cfg.action_l2 * pi.pow(2).mean()
        optimizer_step(actor_loss, self.actor_optim, list(self.actor.parameters()), self.grad_hook)
        return {
            "critic_loss": critic_loss.item(),
            "actor_loss": actor_loss.item(),
            "q_mean": q.detach().mean().item(),
        }

    def update_targets(self) -> None:
        polyak_update(self.actor_target, self.actor, self.config.polyak)
        polyak_update(self.critic_target, self.critic, self.config.polyak)

    def state_dict(self) -> dict[str, Any]:
        return gather_state(self, STATE)

    def load_state_dict(self, state: dict[str, Any]) -> None:
        scatter_state(self, state, STATE)

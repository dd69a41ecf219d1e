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
    GradientHook,
    as_tensor,
    mlp,
    no_gradient_sync,
    optimizer_step,
    polyak_update,
    td_target,
)
from hindsight.config import DDPGConfig, NormalizerConfig
from hindsight.envs.checks import GoalEnvInfo
from hindsight.replay.normalizer import GoalInputNormalizer
from hindsight.replay.sampler import TransitionBatch


class DDPG:
    def __init__(
        self,
        config: DDPGConfig,
        env_info: GoalEnvInfo,
        gamma: float,
        normalizer_config: NormalizerConfig | None = None,
        device: str = "cpu",
        grad_hook: GradientHook = no_gradient_sync,
    ) -> None:
        if env_info.discrete_actions is not None:
            raise ValueError("DDPG needs a continuous (Box) action space; use --algo dqn")
        self.config = config
        self.gamma = gamma
        self.device = torch.device(device)
        self.grad_hook = grad_hook
        self.normalizer = GoalInputNormalizer(
            env_info.obs_dim, env_info.goal_dim, normalizer_config
        )
        in_dim = env_info.obs_dim + env_info.goal_dim
        act_dim = env_info.action_dim
        self.center = (env_info.action_high + env_info.action_low) / 2.0
        self.scale = (env_info.action_high - env_info.action_low) / 2.0
        self.actor = mlp(in_dim, config.hidden_sizes, act_dim).to(self.device)
        self.critic = mlp(in_dim + act_dim, config.hidden_sizes, 1).to(self.device)
        self.actor_target = copy.deepcopy(self.actor)
        self.critic_target = copy.deepcopy(self.critic)
        self.actor_optim = torch.optim.Adam(self.actor.parameters(), lr=config.actor_lr)
        self.critic_optim = torch.optim.Adam(self.critic.parameters(), lr=config.critic_lr)
        self._center_t = as_tensor(self.center, self.device)
        self._scale_t = as_tensor(self.scale, self.device)

    @torch.no_grad()
    def act(
        self, observation: np.ndarray, goal: np.ndarray, explore: bool, rng: np.random.Generator
    ) -> np.ndarray:
        """Actions [B, action_dim] in env units; with `explore`, baselines' noise recipe."""
        inputs = as_tensor(self.normalizer.encode(observation, goal), self.device)
        u = torch.tanh(self.actor(inputs)).cpu().numpy()
        if explore:
            cfg = self.config
            u = np.clip(u + cfg.noise_eps * rng.standard_normal(u.shape), -1.0, 1.0)
            random_u = rng.uniform(-1.0, 1.0, size=u.shape)
            take_random = rng.random((u.shape[0], 1)) < cfg.random_eps
            u = np.where(take_random, random_u, u)
        return (self.center + self.scale * u).astype(np.float32)

    def update(self, batch: TransitionBatch) -> dict[str, float]:
        cfg = self.config
        n = len(batch)
        enc = self.normalizer.encode(
            np.concatenate([batch.observation, batch.next_observation]),
            np.concatenate([batch.goal, batch.goal]),
        )
        both = as_tensor(enc, self.device)
        inputs, next_inputs = both[:n], both[n:]
        action = (as_tensor(batch.action, self.device) - self._center_t) / self._scale_t
        reward = as_tensor(batch.reward, self.device).unsqueeze(-1)
        terminated = as_tensor(batch.terminated, self.device).unsqueeze(-1)

        with torch.no_grad():
            next_action = torch.tanh(self.actor_target(next_inputs))
            next_q = self.critic_target(torch.cat([next_inputs, next_action], -1))
            target = td_target(reward, terminated, next_q, self.gamma, cfg.clip_target)
        q = self.critic(torch.cat([inputs, action], -1))
        critic_loss = F.mse_loss(q, target)
        optimizer_step(
            critic_loss, self.critic_optim, list(self.critic.parameters()), self.grad_hook
        )

        pi = torch.tanh(self.actor(inputs))
        q_pi = self.critic(torch.cat([inputs, pi], -1))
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
        return {
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "actor_target": self.actor_target.state_dict(),
            "critic_target": self.critic_target.state_dict(),
            "actor_optim": self.actor_optim.state_dict(),
            "critic_optim": self.critic_optim.state_dict(),
            "normalizer": self.normalizer.state_dict(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.actor.load_state_dict(state["actor"])
        self.critic.load_state_dict(state["critic"])
        self.actor_target.load_state_dict(state["actor_target"])
        self.critic_target.load_state_dict(state["critic_target"])
        self.actor_optim.load_state_dict(state["actor_optim"])
        self.critic_optim.load_state_dict(state["critic_optim"])
        self.normalizer.load_state_dict(state["normalizer"])

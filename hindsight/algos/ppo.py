"""PPO (Schulman et al. 2017, `--algo ppo`): clipped surrogate objective, GAE(lambda) advantages
(Schulman et al. 2016), a learnt value function, several epochs of minibatches per rollout.

The policy is tanh(x), x ~ N(mean(o || g), exp(log_std)) with a state-independent log std:
its deterministic action tanh(mean) is exactly a DDPG actor, so the two can be copied into
each other (`algos.coop`). Actions stay in range, so DDPG can replay them unchanged. The
log-likelihood of a stored action a is that of x = atanh(a) under the Gaussian; the tanh
Jacobian is the same for old and new policies and cancels in the ratio, so it is left out.

PPO learns from whole episodes (`learn(episodes, reward)`), not from replay minibatches: the
on-policy schedule (`hindsight.training.onpolicy`) calls it once per round. The old
log-probabilities and values are computed at the start of `learn`, before any step, from the
same weights and normaliser that produced the rollout's actions.
"""

from __future__ import annotations

import math
from typing import ClassVar, Literal

import numpy as np
import torch
from torch import nn

from hindsight.algos.actors import TanhActor
from hindsight.algos.common import adam, mlp
from hindsight.algos.encoder import as_tensor
from hindsight.algos.kinds import CAPABILITIES, Capability
from hindsight.algos.learner import LearnerSetup, NetworkLearner
from hindsight.config import PPOConfig
from hindsight.types import EpisodeBatch

ATANH_EDGE = 1.0 - 1e-6
"""Stored actions are clamped to +-this before atanh (tanh saturates to 1.0 in float32)."""


def gae(
    reward: np.ndarray,
    value: np.ndarray,
    next_value: np.ndarray,
    terminated: np.ndarray,
    length: np.ndarray,
    gamma: float,
    lam: float,
) -> np.ndarray:
    """GAE advantages [E, T] of E episodes (Schulman et al. 2016, eq. 16), backwards in t:

        delta_t = r_t + gamma (1 - terminated_t) V(s_t+1) - V(s_t)
        A_t     = delta_t + gamma lam (1 - terminated_t) A_t+1,   A_t = 0 for t >= length

    `reward`, `value` (V(s_t)), `next_value` (V(s_t+1)), `terminated`: [E, T]; `length` [E].
    A termination cuts both the bootstrap and the recursion. A truncation (the episode stops
    at `length` without terminating: a time limit) still bootstraps from V(s_length), only
    the recursion stops there. Rows past `length` are padding and get 0."""
    E, T = reward.shape
    advantage = np.zeros((E, T), np.float64)
    running = np.zeros(E, np.float64)
    for t in range(T - 1, -1, -1):
        going_on = 1.0 - terminated[:, t].astype(np.float64)
        delta = reward[:, t] + gamma * going_on * next_value[:, t] - value[:, t]
        running = np.where(t < length, delta + gamma * lam * going_on * running, 0.0)
        advantage[:, t] = running
    return advantage.astype(np.float32)


def clipped_surrogate(
    log_prob: torch.Tensor, old_log_prob: torch.Tensor, advantage: torch.Tensor, clip: float
) -> torch.Tensor:
    """PPO's loss -E[min(rho A, clip(rho, 1 - eps, 1 + eps) A)], rho = pi / pi_old (eq. 7)."""
    ratio = torch.exp(log_prob - old_log_prob)
    clipped = ratio.clamp(1.0 - clip, 1.0 + clip)
    return -torch.min(ratio * advantage, clipped * advantage).mean()


class GaussianPolicy(nn.Module):
    """mean(o || g) as an MLP (the shape of a DDPG actor) and a learnt log std per action."""

    def __init__(self, in_dim: int, hidden: tuple[int, ...], act_dim: int, log_std: float):
        super().__init__()
        self.mean = mlp(in_dim, hidden, act_dim)
        self.log_std = nn.Parameter(torch.full((act_dim,), float(log_std)))

    def forward(self, inputs: torch.Tensor) -> torch.Tensor:
        return self.mean(inputs)

    def log_prob(self, inputs: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
        """log N(x; mean, std) summed over action dims: [B]."""
        z = (x - self.mean(inputs)) / self.log_std.exp()
        return (-0.5 * z.pow(2) - self.log_std - 0.5 * math.log(2 * math.pi)).sum(-1)

    def entropy(self) -> torch.Tensor:
        """Entropy of the Gaussian before tanh (the squashed one has no closed form)."""
        return (self.log_std + 0.5 * math.log(2 * math.pi * math.e)).sum()


class GaussianTanhActor(TanhActor):
    """`act`: tanh(mean), the evaluation policy; `sample`: tanh(mean + std * N(0, 1)) with
    the noise from `rng`, so rollouts reproduce."""

    net: GaussianPolicy

    def sample(
        self, observation: np.ndarray, goal: np.ndarray, rng: np.random.Generator
    ) -> np.ndarray:
        mean = self._forward(observation, goal).cpu().numpy()
        std = self.net.log_std.detach().exp().cpu().numpy()
        return np.tanh(mean + std * rng.standard_normal(mean.shape))


class PPO(NetworkLearner[PPOConfig, GaussianTanhActor]):
    kind: ClassVar[Literal["on_policy"]] = "on_policy"
    capabilities: ClassVar[frozenset[Capability]] = CAPABILITIES["ppo"]
    """None: it learns from plain observations of its own whole episodes, and explores by
    sampling its own policy."""
    STATE = ("net", "value", "optim")
    ENCODER_KEY = "encoder"

    def __init__(self, config: PPOConfig, setup: LearnerSetup, gamma: float = 0.98) -> None:
        """`setup.target_bounds`: where value targets and bootstrap values are clipped."""
        act_dim = setup.box_action_dim("PPO")
        super().__init__(config, setup)
        self.gamma = gamma
        hidden, in_dim = config.hidden_sizes, setup.in_dim
        self.net = GaussianPolicy(in_dim, hidden, act_dim, config.init_log_std).to(setup.device)
        self.value = mlp(in_dim, hidden, 1).to(setup.device)
        self.params = [*self.net.parameters(), *self.value.parameters()]
        self.optim = adam(self.params, lr=config.lr)
        self._policy = GaussianTanhActor(setup.encoder, self.net)

    @torch.no_grad()
    def values(self, observation: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """V(o || g) [N] as numpy, clipped to the return bounds when given."""
        v = self.value(self.encoder.encode(observation, goal)).squeeze(-1)
        if self.target_bounds is not None:
            v = v.clamp(*self.target_bounds)
        return v.cpu().numpy().astype(np.float64)

    def advantages(
        self, episodes: EpisodeBatch, reward: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(GAE advantages, value targets = advantages + V), both [E, T], for `reward` [E, T]."""
        E, T = reward.shape
        flat = episodes.desired_goal.reshape(E * T, -1)
        obs = episodes.observation
        value = self.values(obs[:, :-1].reshape(E * T, -1), flat).reshape(E, T)
        next_value = self.values(obs[:, 1:].reshape(E * T, -1), flat).reshape(E, T)
        cfg = self.config
        advantage = gae(
            reward, value, next_value, episodes.terminated, episodes.length, self.gamma,
            cfg.gae_lambda,
        )  # fmt: skip
        returns = advantage + value
        if self.target_bounds is not None:
            returns = np.clip(returns, *self.target_bounds)
        return advantage, returns.astype(np.float32)

    def learn(
        self, episodes: EpisodeBatch, reward: np.ndarray, rng: np.random.Generator
    ) -> dict[str, float]:
        """`epochs` passes of shuffled minibatches over the real steps of `episodes`, whose
        per-step rewards for their own goals are `reward` [E, T]. Metrics of the last pass."""
        cfg = self.config
        advantage, returns = self.advantages(episodes, reward)
        T = reward.shape[1]
        valid = np.arange(T)[None, :] < episodes.length[:, None]  # [E, T] real steps
        inputs = self.encoder.encode(
            episodes.observation[:, :-1][valid], episodes.desired_goal[valid]
        )
        unit = self.actions.to_unit(as_tensor(episodes.action[valid], inputs.device))
        x = torch.atanh(unit.clamp(-ATANH_EDGE, ATANH_EDGE))
        with torch.no_grad():
            old_log_prob = self.net.log_prob(inputs, x)
        adv = as_tensor(advantage[valid], inputs.device)
        ret = as_tensor(returns[valid], inputs.device)
        n = int(valid.sum())
        stats: dict[str, list[float]] = {}
        for _ in range(cfg.epochs):
            order = torch.as_tensor(rng.permutation(n), device=inputs.device)
            for start in range(0, n, cfg.minibatch_size):
                rows = order[start : start + cfg.minibatch_size]
                step = self._step(inputs[rows], x[rows], old_log_prob[rows], adv[rows], ret[rows])
                for k, v in step.items():
                    stats.setdefault(k, []).append(v)
        per_epoch = math.ceil(n / cfg.minibatch_size)
        last = {k: float(np.mean(v[-per_epoch:])) for k, v in stats.items()}
        return {**last, "ppo_log_std": self.net.log_std.mean().item(), "ppo_rollout_steps": n}

    def _step(
        self,
        inputs: torch.Tensor,
        x: torch.Tensor,
        old_log_prob: torch.Tensor,
        advantage: torch.Tensor,
        returns: torch.Tensor,
    ) -> dict[str, float]:
        cfg = self.config
        if cfg.normalize_advantage and advantage.numel() > 1:
            advantage = (advantage - advantage.mean()) / (advantage.std() + 1e-8)
        log_prob = self.net.log_prob(inputs, x)
        policy_loss = clipped_surrogate(log_prob, old_log_prob, advantage, cfg.clip_range)
        value_loss = (self.value(inputs).squeeze(-1) - returns).pow(2).mean()
        entropy = self.net.entropy()
        loss = policy_loss + cfg.vf_coef * value_loss - cfg.ent_coef * entropy
        self.optim.zero_grad(set_to_none=True)
        loss.backward()
        self.grad_hook(self.params)
        nn.utils.clip_grad_norm_(self.params, cfg.max_grad_norm)
        self.optim.step()
        with torch.no_grad():
            log_ratio = log_prob - old_log_prob
            approx_kl = ((log_ratio.exp() - 1) - log_ratio).mean()  # Schulman's k3 estimator
            clip_frac = ((log_ratio.exp() - 1).abs() > cfg.clip_range).float().mean()
        return {
            "ppo_policy_loss": policy_loss.item(),
            "ppo_value_loss": value_loss.item(),
            "ppo_entropy": entropy.item(),
            "ppo_approx_kl": approx_kl.item(),
            "ppo_clip_frac": clip_frac.item(),
        }

"""Actors: a policy network and its input encoder, able to act without the learner.

A learner's `policy()` shares its live modules (acting in the training process sees every
update at once). `snapshot()` is a CPU copy that shares nothing and pickles: it is what goes
to another process to act there, and `load_state_dict` refreshes it with newer weights.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import torch
from torch import nn

from hindsight.algos.encoder import InputEncoder
from hindsight.algos.noisy import NoisyMLP


class _NetActor:
    def __init__(self, encoder: InputEncoder, net: nn.Module) -> None:
        self.encoder = encoder
        self.net = net

    @torch.no_grad()
    def _forward(self, observation: np.ndarray, goal: np.ndarray) -> torch.Tensor:
        return self.net(self.encoder.encode(observation, goal))

    def begin_episodes(self, mask: np.ndarray) -> None:
        """The encoder's acting memory (a stack encoder's frames) restarts in masked rows."""
        self.encoder.begin_episodes(mask)

    def state_dict(self) -> dict[str, Any]:
        return {"net": self.net.state_dict(), "normalizer": self.encoder.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.net.load_state_dict(state["net"])
        self.encoder.load_state_dict(state["normalizer"])

    def snapshot(self) -> Any:
        """A detached CPU copy of this actor (weights and normaliser), safe to pickle."""
        clone = copy.copy(self)
        clone.net = copy.deepcopy(self.net).cpu()
        clone.encoder = copy.deepcopy(self.encoder)
        clone.encoder.to(torch.device("cpu"))
        return clone


class TanhActor(_NetActor):
    """Deterministic policy tanh(net(o || g)) in [-1, 1] units (DDPG, TD3)."""

    def act(self, observation: np.ndarray, goal: np.ndarray) -> np.ndarray:
        return torch.tanh(self._forward(observation, goal)).cpu().numpy()


class SquashedGaussianActor(_NetActor):
    """tanh(x), x ~ N(mean, std) from one head of 2 * action_dim outputs (SAC). Acting
    deterministically takes the mean; `sample` draws from `rng` so rollouts reproduce."""

    def __init__(
        self, encoder: InputEncoder, net: nn.Module, log_std_bounds: tuple[float, ...]
    ) -> None:
        super().__init__(encoder, net)
        self.log_std_bounds = log_std_bounds

    def distribution(self, inputs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(mean, clamped log std) of x for encoded inputs; used by updates too."""
        mean, log_std = self.net(inputs).chunk(2, dim=-1)
        low, high = self.log_std_bounds
        return mean, log_std.clamp(low, high)

    @torch.no_grad()
    def _mean_log_std(self, observation: np.ndarray, goal: np.ndarray) -> tuple[Any, Any]:
        mean, log_std = self.distribution(self.encoder.encode(observation, goal))
        return mean.cpu().numpy(), log_std.cpu().numpy()

    def act(self, observation: np.ndarray, goal: np.ndarray) -> np.ndarray:
        return np.tanh(self._mean_log_std(observation, goal)[0])

    def sample(
        self, observation: np.ndarray, goal: np.ndarray, rng: np.random.Generator
    ) -> np.ndarray:
        mean, log_std = self._mean_log_std(observation, goal)
        return np.tanh(mean + np.exp(log_std) * rng.standard_normal(mean.shape))


class GreedyQActor(_NetActor):
    """argmax_a Q(o || g, a), as float rows [B, 1] holding the action index (DQN)."""

    def __init__(
        self, encoder: InputEncoder, net: nn.Module, num_actions: int, reward_dim: int = 1
    ) -> None:
        super().__init__(encoder, net)
        self.num_actions = num_actions
        self.reward_dim = reward_dim
        """Outputs per action (multi-reward critics); actions are ranked by their mean."""

    def act(self, observation: np.ndarray, goal: np.ndarray) -> np.ndarray:
        values = self._forward(observation, goal)
        if self.reward_dim > 1:
            values = values.view(values.shape[0], self.num_actions, self.reward_dim).mean(-1)
        index = values.argmax(-1).cpu().numpy()
        return index.astype(np.float32).reshape(-1, 1)


class NoisyTanhActor(TanhActor):
    """tanh(net(o || g)) with a `NoisyMLP`: `act` is noise-free (evaluation), `act_noisy`
    gives row i the stored noise of head i mod heads (exploration), `renoise` re-draws it."""

    net: NoisyMLP

    @torch.no_grad()
    def _forward(self, observation: np.ndarray, goal: np.ndarray) -> torch.Tensor:
        return self.net.noise_free(self.encoder.encode(observation, goal))

    @torch.no_grad()
    def act_noisy(self, observation: np.ndarray, goal: np.ndarray) -> np.ndarray:
        inputs = self.encoder.encode(observation, goal)
        heads = torch.arange(inputs.shape[0], device=inputs.device) % self.net.heads
        return torch.tanh(self.net.forward_heads(inputs, heads)).cpu().numpy()

    @property
    def num_layers(self) -> int:
        return len(self.net.noisy)

    def renoise(self, heads: np.ndarray, rng: np.random.Generator, layer: int | None) -> None:
        self.net.renoise(heads, rng, layer)

"""Exploration: how the rollout turns an actor's choices into exploring ones.

Each piece has `select(actor, observation, goal, rng)` for all envs at one step, `reset(mask)`
when episodes start (per-env state such as Ornstein-Uhlenbeck noise restarts there) and a
state dict for checkpoints (epsilon's step clock). Actions are in the actor's units: [-1, 1]
for Box actions, indices for discrete ones. Evaluation calls `actor.act` and no exploration.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hindsight.types import Actor, StochasticActor


class GaussianExploration:
    """Baselines' recipe in [-1, 1] units: add N(0, noise_eps) noise and clip; then, with
    probability random_eps per row, replace the action by a uniform random one."""

    def __init__(self, noise_eps: float, random_eps: float) -> None:
        self.noise_eps = noise_eps
        self.random_eps = random_eps

    def select(
        self, actor: Actor, observation: np.ndarray, goal: np.ndarray, rng: np.random.Generator
    ) -> np.ndarray:
        u = actor.act(observation, goal)
        u = np.clip(u + self.noise_eps * rng.standard_normal(u.shape), -1.0, 1.0)
        random_u = rng.uniform(-1.0, 1.0, size=u.shape)
        take_random = rng.random((u.shape[0], 1)) < self.random_eps
        return np.where(take_random, random_u, u)

    def reset(self, mask: np.ndarray) -> None:
        """Stateless: nothing restarts with an episode."""

    def metrics(self) -> dict[str, float]:
        return {}

    def state_dict(self) -> dict[str, Any]:
        return {}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Stateless."""


class PolicySampling:
    """Explore by sampling the actor's own distribution (SAC); evaluation takes its mean."""

    def select(
        self,
        actor: StochasticActor,
        observation: np.ndarray,
        goal: np.ndarray,
        rng: np.random.Generator,
    ) -> np.ndarray:
        return actor.sample(observation, goal, rng)

    def reset(self, mask: np.ndarray) -> None:
        """Stateless."""

    def metrics(self) -> dict[str, float]:
        return {}

    def state_dict(self) -> dict[str, Any]:
        return {}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Stateless."""


class EpsilonGreedy:
    """With probability epsilon a uniform random action index, else the actor's. Epsilon falls
    linearly from `start` to `end` over `decay_steps` exploring env steps (rows acted on)."""

    def __init__(self, num_actions: int, start: float, end: float, decay_steps: int) -> None:
        self.num_actions = num_actions
        self.start, self.end, self.decay_steps = start, end, decay_steps
        self.steps = 0
        """Rows acted on with exploration so far: the clock of the schedule."""

    @property
    def epsilon(self) -> float:
        if self.steps >= self.decay_steps:
            return self.end
        return self.start + (self.steps / self.decay_steps) * (self.end - self.start)

    def select(
        self, actor: Actor, observation: np.ndarray, goal: np.ndarray, rng: np.random.Generator
    ) -> np.ndarray:
        action = actor.act(observation, goal).reshape(-1)
        n = action.shape[0]
        take_random = rng.random(n) < self.epsilon
        action = np.where(take_random, rng.integers(0, self.num_actions, size=n), action)
        self.steps += n
        return action.astype(np.float32).reshape(-1, 1)

    def reset(self, mask: np.ndarray) -> None:
        """The schedule runs over the whole run, not per episode."""

    def metrics(self) -> dict[str, float]:
        return {"epsilon": self.epsilon}

    def state_dict(self) -> dict[str, Any]:
        return {"steps": self.steps}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.steps = int(state["steps"])

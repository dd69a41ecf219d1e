"""Exploration: how the rollout turns an actor's choices into exploring ones.

Each piece has `select(actor, observation, goal, rng)` for all envs at one step, `reset(mask)`
when episodes start (per-env state such as Ornstein-Uhlenbeck noise restarts there) and a
state dict for checkpoints (epsilon's step clock). Actions are in the actor's units: [-1, 1]
for Box actions, indices for discrete ones. Evaluation calls `actor.act` and no exploration.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from hindsight.types import Acting, Actor, Exploration, StochasticActor


class Stateless:
    """The no-op half of the Exploration protocol, for pieces with nothing to restart or save."""

    def reset(self, mask: np.ndarray) -> None:
        """Nothing restarts with an episode."""

    def metrics(self) -> dict[str, float]:
        return {}

    def state_dict(self) -> dict[str, Any]:
        return {}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Nothing to restore."""


class GaussianExploration(Stateless):
    """Baselines' recipe in [-1, 1] units: add N(0, noise_eps) noise and clip; then, with
    probability random_eps per row, replace the action by a uniform random one."""

    def __init__(self, noise_eps: float, random_eps: float) -> None:
        self.noise_eps = noise_eps
        self.random_eps = random_eps

    def select(
        self, actor: Acting, observation: np.ndarray, goal: np.ndarray, rng: np.random.Generator
    ) -> np.ndarray:
        u = actor.act(observation, goal)
        u = np.clip(u + self.noise_eps * rng.standard_normal(u.shape), -1.0, 1.0)
        random_u = rng.uniform(-1.0, 1.0, size=u.shape)
        take_random = rng.random((u.shape[0], 1)) < self.random_eps
        return np.where(take_random, random_u, u)


class PolicySampling(Stateless):
    """Explore by sampling the actor's own distribution (SAC); evaluation takes its mean."""

    def select(
        self,
        actor: StochasticActor,
        observation: np.ndarray,
        goal: np.ndarray,
        rng: np.random.Generator,
    ) -> np.ndarray:
        return actor.sample(observation, goal, rng)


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
        self, actor: Acting, observation: np.ndarray, goal: np.ndarray, rng: np.random.Generator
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


class OrnsteinUhlenbeck:
    """Temporally correlated action noise, one process per env (Lillicrap et al.'s DDPG):
    x <- x + theta (0 - x) dt + sigma sqrt(dt) N(0, 1), added to the actor's action and
    clipped to [-1, 1]. `reset(mask)` restarts the processes of the envs whose episode starts
    at 0, so no episode inherits another's drift.

    With a = 1 - theta dt the stationary variance is sigma^2 dt / (1 - a^2), which tends to the
    continuous process's sigma^2 / (2 theta) as dt -> 0. The drift lasts about 1 / (theta dt)
    steps: long pushes in one direction, which random per-step noise almost never produces
    (what MountainCar needs to climb the hill).
    """

    def __init__(self, theta: float, sigma: float, dt: float = 1.0) -> None:
        self.theta, self.sigma, self.dt = theta, sigma, dt
        self.state: np.ndarray | None = None
        """[E, action_dim] current noise; None until the first select (sized from it)."""

    @property
    def stationary_std(self) -> float:
        a = 1.0 - self.theta * self.dt
        return float(self.sigma * np.sqrt(self.dt / (1.0 - a * a)))

    def step(self, shape: tuple[int, ...], rng: np.random.Generator) -> np.ndarray:
        """Advance every process one step and return the new noise [E, action_dim]."""
        if self.state is None or self.state.shape != shape:
            self.state = np.zeros(shape)
        drift = -self.theta * self.state * self.dt
        self.state = self.state + drift + self.sigma * np.sqrt(self.dt) * rng.standard_normal(shape)
        return self.state

    def select(
        self, actor: Acting, observation: np.ndarray, goal: np.ndarray, rng: np.random.Generator
    ) -> np.ndarray:
        u = actor.act(observation, goal)
        return np.clip(u + self.step(u.shape, rng), -1.0, 1.0)

    def reset(self, mask: np.ndarray) -> None:
        if self.state is not None and self.state.shape[0] == mask.shape[0]:
            self.state[mask] = 0.0

    def metrics(self) -> dict[str, float]:
        return {}

    def state_dict(self) -> dict[str, Any]:
        return {"state": None if self.state is None else self.state.copy()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.state = None if state["state"] is None else np.array(state["state"])


class HeadActor(Actor, Protocol):
    """An actor with stored noise samples, one per env (`NoisyTanhActor`)."""

    @property
    def num_layers(self) -> int: ...

    def act_noisy(self, observation: np.ndarray, goal: np.ndarray) -> np.ndarray: ...

    def renoise(self, heads: np.ndarray, rng: np.random.Generator, layer: int | None) -> None: ...


class NoisyHeads:
    """Explore with the actor's own parameter noise: env i acts with noise head i, which is
    re-drawn when its episode starts, in every layer (`all`) or in one layer at a time, the
    layer cycling from one reset to the next (`one_layer`, a partial re-noise). The
    first episode draws every layer. `reset` only records the mask (it has no rng or actor);
    the next `select` applies it."""

    def __init__(self, renoise: str = "one_layer") -> None:
        self.renoise = renoise
        self.resets = 0
        """Episode starts seen so far: the clock that picks the layer to re-draw."""
        self.pending: np.ndarray | None = None
        self.drawn = False

    def select(
        self, actor: HeadActor, observation: np.ndarray, goal: np.ndarray, rng: np.random.Generator
    ) -> np.ndarray:
        if self.pending is not None:
            first = not self.drawn
            layer = None if first or self.renoise == "all" else self.resets % actor.num_layers
            actor.renoise(self.pending, rng, layer)
            self.resets += 0 if first else 1
            self.pending, self.drawn = None, True
        return actor.act_noisy(observation, goal)

    def reset(self, mask: np.ndarray) -> None:
        self.pending = mask.copy() if self.pending is None else self.pending | mask

    def metrics(self) -> dict[str, float]:
        return {}

    def state_dict(self) -> dict[str, Any]:
        return {"resets": self.resets, "drawn": self.drawn}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.resets, self.drawn = int(state["resets"]), bool(state["drawn"])


class RandomStart:
    """Uniform random actions for the first `rows` env steps this process acts on, then the
    learner's own exploration (`inner`). Random first steps fill the replay with actions
    spread over the whole action space before the actor has learnt anything (TD3's
    start_timesteps, SB3's learning_starts); updates run on their schedule meanwhile.
    Box actions are drawn in [-1, 1], discrete ones as indices below `num_actions`."""

    def __init__(
        self, inner: Exploration, rows: int, action_dim: int, num_actions: int | None = None
    ) -> None:
        self.inner = inner
        self.left = rows
        """Env steps still to act on at random (counted in rows of the vector env)."""
        self.action_dim, self.num_actions = action_dim, num_actions

    def select(
        self, actor: Any, observation: np.ndarray, goal: np.ndarray, rng: np.random.Generator
    ) -> np.ndarray:
        n = observation.shape[0]
        if self.left <= 0:
            return self.inner.select(actor, observation, goal, rng)
        if self.num_actions is None:
            random_u = rng.uniform(-1.0, 1.0, size=(n, self.action_dim))
        else:
            random_u = rng.integers(0, self.num_actions, size=(n, 1)).astype(np.float32)
        if self.left < n:  # the last random step: the remaining rows act as the learner does
            own = self.inner.select(actor, observation, goal, rng)
            random_u = np.where(np.arange(n)[:, None] < self.left, random_u, own)
        self.left -= n
        return random_u

    def reset(self, mask: np.ndarray) -> None:
        self.inner.reset(mask)

    def metrics(self) -> dict[str, float]:
        return self.inner.metrics()

    def state_dict(self) -> dict[str, Any]:
        return {"random_left": self.left, "inner": self.inner.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.left = int(state["random_left"])
        self.inner.load_state_dict(state["inner"])

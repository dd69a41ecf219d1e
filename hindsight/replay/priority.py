"""Prioritised replay by TD error (Schaul et al., "Prioritized Experience Replay", 2016).

Priorities are per stored transition (episode row e, step t), leaf e * T + t of a sum tree; a
relabeled sample uses, and updates, the priority of its transition whatever goal it carries.
The tree is a flat numpy array; setting and sampling walk it one level at a time for the
whole batch at once, so no Python loop runs over samples (only over the ~log2(C T) levels).
"""

from __future__ import annotations

from typing import Any

import numpy as np


class SumTree:
    """Binary sum tree over `size` non-negative leaves: tree[1] is the total, the children of
    node i are 2i and 2i + 1, leaf j is node `offset + j`."""

    def __init__(self, size: int) -> None:
        if size < 1:
            raise ValueError(f"sum tree size must be >= 1 (got {size})")
        self.size = size
        self.offset = 1 << max(0, (size - 1).bit_length())
        self.tree = np.zeros(2 * self.offset, np.float64)

    @property
    def total(self) -> float:
        return float(self.tree[1])

    def get(self, index: np.ndarray) -> np.ndarray:
        return self.tree[self.offset + np.asarray(index)]

    def set(self, index: np.ndarray, value: np.ndarray) -> None:
        """Leaves `index` <- `value` (with repeats the last one wins), then every ancestor is
        recomputed from its two children, one level at a time."""
        value = np.asarray(value, np.float64)
        if (value < 0).any() or not np.isfinite(value).all():
            raise ValueError("sum tree values must be finite and >= 0")
        node = self.offset + np.asarray(index, np.int64).reshape(-1)
        if node.size == 0:
            return
        self.tree[node] = value
        while node[0] > 1:
            node = node >> 1
            self.tree[node] = self.tree[2 * node] + self.tree[2 * node + 1]

    def find(self, mass: np.ndarray) -> np.ndarray:
        """Leaf index whose cumulative-sum interval holds each `mass` in [0, total)."""
        node = np.ones(mass.shape[0], np.int64)
        mass = np.asarray(mass, np.float64).copy()
        while node.size and node[0] < self.offset:
            left = self.tree[2 * node]
            right = (mass >= left) & (self.tree[2 * node + 1] > 0)
            mass -= left * right
            node = 2 * node + right
        return node - self.offset

    def sample(self, batch_size: int, rng: np.random.Generator) -> np.ndarray:
        """Leaves drawn with probability value / total, stratified: one draw in each of
        `batch_size` equal slices of the total mass (as Schaul et al. do)."""
        if self.total <= 0:
            raise ValueError("cannot sample from a sum tree whose total is 0")
        mass = (np.arange(batch_size) + rng.random(batch_size)) * (self.total / batch_size)
        return self.find(np.minimum(mass, np.nextafter(self.total, 0.0)))


class TransitionPriorities:
    """Priorities p_i = (|TD error| + eps)^alpha of the transitions of an episode storage.

    New transitions enter at the largest priority seen so far, so each is replayed at least
    once soon; steps past an episode's length have priority 0 and are never drawn. With
    `beta_final`, beta moves linearly from `beta` to it over `anneal_updates` priority
    updates (Schaul et al. anneal it to 1 by the end of training), then stays there.
    """

    def __init__(
        self,
        capacity: int,
        horizon: int,
        alpha: float,
        beta: float,
        eps: float,
        beta_final: float | None = None,
        anneal_updates: int = 0,
    ):
        self.horizon = horizon
        self.alpha, self.beta, self.eps = alpha, beta, eps
        self.beta_final, self.anneal_updates = beta_final, anneal_updates
        self.tree = SumTree(capacity * horizon)
        self.max_priority = 1.0
        self.updates = 0
        """Calls of `update` so far: the clock of beta's annealing."""

    @property
    def current_beta(self) -> float:
        if self.beta_final is None or self.anneal_updates <= 0:
            return self.beta
        done = min(1.0, self.updates / self.anneal_updates)
        return self.beta + done * (self.beta_final - self.beta)

    def added(self, rows: np.ndarray, lengths: np.ndarray) -> None:
        """Episode rows just (over)written, with their lengths: fresh priorities."""
        steps = np.arange(self.horizon)
        leaves = (np.asarray(rows)[:, None] * self.horizon + steps).reshape(-1)
        value = np.where(steps[None, :] < np.asarray(lengths)[:, None], self.max_priority, 0.0)
        self.tree.set(leaves, value.reshape(-1))

    def sample(
        self, batch_size: int, num_transitions: int, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(episode rows, steps, importance weights [B] float32). Weights are
        (N P(i))^-beta over N stored transitions, divided by the batch's largest."""
        leaf = self.tree.sample(batch_size, rng)
        prob = self.tree.get(leaf) / self.tree.total
        weight = (num_transitions * prob) ** -self.current_beta
        weight /= weight.max()
        return leaf // self.horizon, leaf % self.horizon, weight.astype(np.float32)

    def update(self, transition: np.ndarray, td_error: np.ndarray) -> None:
        """New priorities of the transitions (leaf ids) just learnt from."""
        priority = (np.abs(np.asarray(td_error, np.float64)) + self.eps) ** self.alpha
        self.max_priority = max(self.max_priority, float(priority.max()))
        self.tree.set(transition, priority)
        self.updates += 1

    def state_dict(self) -> dict[str, Any]:
        """The leaves, the running maximum and the annealing clock: what a resume needs to
        draw the same transitions with the same weights."""
        leaves = self.tree.get(np.arange(self.tree.size)).copy()
        return {"leaves": leaves, "max_priority": self.max_priority, "updates": self.updates}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        leaves = np.asarray(state["leaves"], np.float64)
        if leaves.shape != (self.tree.size,):
            raise ValueError(
                f"checkpoint priorities have {leaves.shape[0]} leaves, this storage "
                f"{self.tree.size}: resume with the run's own buffer_size"
            )
        self.tree.set(np.arange(self.tree.size), leaves)
        self.max_priority = float(state["max_priority"])
        self.updates = int(state["updates"])

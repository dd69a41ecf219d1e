"""The paper's bit-flipping task (HER paper section 3.1), registered as `BitFlipping-v0`.

State and goal are in {0,1}^n, action i flips bit i, an episode lasts at most n steps. Both the
initial state and the goal are drawn uniformly at random every episode: that is the paper's
task. Stable-Baselines3's BitFlippingEnv always targets all ones, an easier problem.

The episode ends when the state equals the goal (`terminate_on_success`, on by default):
without it, a policy that reaches the goal early can only leave it again (every action flips
a bit), so "success at the final step" would depend on the parity of the steps left over.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np


class BitFlippingEnv(gym.Env[dict[str, Any], np.int64]):
    """Goal env with observation = achieved_goal = the bits, desired_goal = the target bits."""

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(self, n_bits: int = 10, terminate_on_success: bool = True) -> None:
        whole = isinstance(n_bits, (int, np.integer)) and not isinstance(n_bits, bool)
        if not whole or n_bits < 1:
            raise ValueError(
                f"BitFlipping n_bits must be >= 1, a whole number (got {n_bits!r}); "
                "e.g. --env-kwargs '{\"n_bits\": 10}'"
            )
        if not isinstance(terminate_on_success, (bool, np.bool_)):
            raise ValueError(
                "BitFlipping terminate_on_success must be true or false (got "
                f"{terminate_on_success!r}); give a JSON true or false"
            )
        self.n_bits = int(n_bits)
        self.terminate_on_success = bool(terminate_on_success)
        self.max_episode_steps = self.n_bits
        """Horizon T = n (paper section 3.1); read by `inspect_goal_env`."""
        bits = gym.spaces.Box(0.0, 1.0, (self.n_bits,), np.float32)
        self.observation_space = gym.spaces.Dict(
            {"observation": bits, "achieved_goal": bits, "desired_goal": bits}
        )
        self.action_space = gym.spaces.Discrete(self.n_bits)
        self._state = np.zeros(self.n_bits, np.float32)
        self._goal = np.zeros(self.n_bits, np.float32)
        self._steps = 0

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        self._state = self._random_bits()
        self._goal = self._random_bits()
        self._steps = 0
        return self._obs(), {"is_success": float(self._success())}

    def step(
        self, action: np.int64 | int
    ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        index = int(action)
        if not 0 <= index < self.n_bits:
            raise ValueError(f"action {index} out of range: BitFlipping has {self.n_bits} actions")
        self._state[index] = 1.0 - self._state[index]
        self._steps += 1
        success = self._success()
        reward = float(self.compute_reward(self._state, self._goal, {}))
        terminated = success and self.terminate_on_success
        truncated = not terminated and self._steps >= self.max_episode_steps
        return self._obs(), reward, terminated, truncated, {"is_success": float(success)}

    def compute_reward(
        self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any
    ) -> np.ndarray:
        """0 where all bits match, -1 elsewhere; any leading batch shape [..., n]."""
        return bits_equal(achieved_goal, desired_goal).astype(np.float32) - 1.0

    def compute_terminated(
        self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any
    ) -> np.ndarray:
        """True where the goal is reached and episodes end on success (HER recomputes this
        for relabeled goals instead of copying the real goal's flag)."""
        return bits_equal(achieved_goal, desired_goal) & self.terminate_on_success

    def _random_bits(self) -> np.ndarray:
        return self.np_random.integers(0, 2, size=self.n_bits).astype(np.float32)

    def _success(self) -> bool:
        return bool(bits_equal(self._state, self._goal))

    def _obs(self) -> dict[str, np.ndarray]:
        state = self._state.copy()
        return {
            "observation": state,
            "achieved_goal": state.copy(),
            "desired_goal": self._goal.copy(),
        }


def bits_equal(achieved_goal: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
    """Row-wise equality of bit vectors (rounded, so float storage cannot break it)."""
    return np.all(np.rint(achieved_goal) == np.rint(desired_goal), axis=-1)

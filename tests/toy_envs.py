"""Tiny envs for error-path tests, importable as `tests.toy_envs:ClassName`."""

from __future__ import annotations

import gymnasium as gym
import numpy as np


class PointGoalEnv(gym.Env):
    """A 2-D point that moves by its action; success within 0.1 of the goal. Horizon 10."""

    metadata: dict = {"render_modes": []}

    def __init__(self) -> None:
        box = gym.spaces.Box(-np.inf, np.inf, (2,), np.float64)
        self.observation_space = gym.spaces.Dict(
            {"observation": box, "achieved_goal": box, "desired_goal": box}
        )
        self.action_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.max_episode_steps = 10
        self.pos = np.zeros(2)
        self.goal = np.zeros(2)

    def _obs(self) -> dict:
        return {
            "observation": self.pos.copy(),
            "achieved_goal": self.pos.copy(),
            "desired_goal": self.goal.copy(),
        }

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.pos = np.zeros(2)
        self.goal = self.np_random.uniform(-1, 1, 2)
        return self._obs(), {}

    def step(self, action):
        self.pos = np.clip(self.pos + 0.2 * np.asarray(action), -1, 1)
        reward = float(self.compute_reward(self.pos, self.goal, {}))
        return self._obs(), reward, False, False, {"is_success": float(reward == 0.0)}

    def compute_reward(self, achieved_goal, desired_goal, info):
        distance = np.linalg.norm(np.asarray(achieved_goal) - desired_goal, axis=-1)
        return -(distance > 0.1).astype(np.float32)


class ScalarRewardEnv(PointGoalEnv):
    """compute_reward written for one goal at a time: the classic non-vectorised mistake."""

    def compute_reward(self, achieved_goal, desired_goal, info):
        return -1.0 if float(np.linalg.norm(achieved_goal - desired_goal)) > 0.1 else 0.0


class NoRewardEnv(PointGoalEnv):
    compute_reward = None  # type: ignore[assignment]


class FlatObsEnv(PointGoalEnv):
    def __init__(self) -> None:
        super().__init__()
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (2,), np.float64)


class MissingGoalKeyEnv(PointGoalEnv):
    def __init__(self) -> None:
        super().__init__()
        box = gym.spaces.Box(-np.inf, np.inf, (2,), np.float64)
        self.observation_space = gym.spaces.Dict({"observation": box, "desired_goal": box})


class NanObservationEnv(PointGoalEnv):
    """Returns a NaN observation at its 25th step (the third episode): a broken sensor."""

    def __init__(self) -> None:
        super().__init__()
        self.steps = 0

    def step(self, action):
        obs, reward, terminated, truncated, info = super().step(action)
        self.steps += 1
        if self.steps == 25:
            obs["observation"][0] = np.nan
        return obs, reward, terminated, truncated, info


class NanRewardEnv(PointGoalEnv):
    """compute_reward turns NaN after its first 150 calls: a reward with a 0/0 in it. The
    start-up probes step one instance about 100 times, and that instance then computes the
    replay's rewards, so the NaN comes a few epochs into training."""

    def __init__(self) -> None:
        super().__init__()
        self.reward_calls = 0

    def compute_reward(self, achieved_goal, desired_goal, info):
        self.reward_calls += 1
        reward = super().compute_reward(achieved_goal, desired_goal, info)
        return reward * np.nan if self.reward_calls > 150 else reward


class WidePointGoalEnv(PointGoalEnv):
    """PointGoalEnv with goals in [-goal_range, goal_range]^2 and success within `tolerance`:
    a sparse task that random episodes solve now and then, for on-policy learning tests."""

    def __init__(self, tolerance: float = 0.15, goal_range: float = 0.6) -> None:
        super().__init__()
        self.tolerance = tolerance
        self.goal_range = goal_range

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed, options=options)
        self.goal = self.np_random.uniform(-self.goal_range, self.goal_range, 2)
        return self._obs(), {}

    def compute_reward(self, achieved_goal, desired_goal, info):
        distance = np.linalg.norm(np.asarray(achieved_goal) - desired_goal, axis=-1)
        return -(distance > self.tolerance).astype(np.float32)


class FailingStepEnv(PointGoalEnv):
    """Raises `error` at its step number `after`: an env that breaks mid-run."""

    def __init__(self, error: str = "KeyError", after: int = 25) -> None:
        super().__init__()
        self.error, self.after, self.steps = error, after, 0

    def step(self, action):
        self.steps += 1
        if self.steps >= self.after:
            import gymnasium.error

            errors = {
                "KeyError": KeyError("joint_7"),
                "ValueError": ValueError("bad physics state"),
                "RuntimeError": RuntimeError("simulator lost"),
                "AssertionError": AssertionError("contact buffer overflow"),
                "MemoryError": MemoryError(),
                "GymError": gymnasium.error.ResetNeeded("step after done"),
            }
            raise errors[self.error]
        return super().step(action)


class NanStepRewardEnv(PointGoalEnv):
    """step() returns a NaN reward while compute_reward stays finite."""

    def step(self, action):
        obs, _, terminated, truncated, info = super().step(action)
        return obs, float("nan"), terminated, truncated, info


class EarlyEndEnv(PointGoalEnv):
    """PointGoalEnv whose episodes end after 1 to 10 steps, drawn at reset: runs on
    differently seeded ranks collect different numbers of env steps per cycle."""

    def reset(self, *, seed=None, options=None):
        obs, info = super().reset(seed=seed, options=options)
        self.steps_left = int(self.np_random.integers(1, 11))
        return obs, info

    def step(self, action):
        obs, reward, _, truncated, info = super().step(action)
        self.steps_left -= 1
        return obs, reward, self.steps_left == 0, truncated, info


class CountedEnv(FailingStepEnv):
    """Counts its open instances (`OPEN`, by name), so a test sees which envs a run closed;
    raises at step `after` as FailingStepEnv does (never, by default)."""

    OPEN: dict[str, int] = {}

    def __init__(self, name: str = "run", after: int = 10**9) -> None:
        super().__init__("RuntimeError", after)
        self.name, self.closed = name, False
        CountedEnv.OPEN[name] = CountedEnv.OPEN.get(name, 0) + 1

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            CountedEnv.OPEN[self.name] -= 1
        super().close()

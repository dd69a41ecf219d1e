"""Importing this module registers an env id, as packages do: `tests.envs.registering:Id`."""

import gymnasium as gym

gym.register(
    "LineGoalRegistered-v0", entry_point="tests.envs.synthetic:LineGoalEnv", max_episode_steps=6
)

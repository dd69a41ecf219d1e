"""Capture and restore the random generators inside envs, for bit-exact resume.

Episodes are always collected from a fresh reset, so between cycles the only env state that
shapes the future is the generators that `reset` draws initial states and goals from. They are
found generically: every `np.random.Generator` held by any layer of each env's chain, where a
layer's inner env is its `env` attribute, whether it is a `gym.Wrapper` or an adapter such as
`GoalAdapter` that is a plain `gym.Env` holding the env it adapts.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np


def _layers(env: gym.Env) -> list[Any]:
    chain = [env]
    while True:
        # vars(): the layer's own attribute, not one a Wrapper forwards from further in.
        inner = vars(chain[-1]).get("env")
        if not isinstance(inner, gym.Env) or any(inner is layer for layer in chain):
            return chain
        chain.append(inner)


def generator_states(envs: gym.vector.VectorEnv) -> list[dict[str, Any]] | None:
    """Per sub-env {"layer.attr": bit generator state}; None for envs in other processes."""
    sub_envs = getattr(envs, "envs", None)
    if sub_envs is None:
        return None
    states = []
    for env in sub_envs:
        found = {}
        for depth, layer in enumerate(_layers(env)):
            for name, value in vars(layer).items():
                if isinstance(value, np.random.Generator):
                    found[f"{depth}.{name}"] = value.bit_generator.state
        states.append(found)
    return states


def restore_generator_states(envs: gym.vector.VectorEnv, states: list[dict[str, Any]]) -> bool:
    """Put saved generator states back; False if the envs cannot be reached (async)."""
    sub_envs = getattr(envs, "envs", None)
    if sub_envs is None or len(sub_envs) != len(states):
        return False
    for env, found in zip(sub_envs, states, strict=True):
        layers = _layers(env)
        for key, state in found.items():
            depth, name = key.split(".", 1)
            layer = layers[int(depth)]
            generator = getattr(layer, name, None)
            if not isinstance(generator, np.random.Generator):
                # The env had not drawn yet when a fresh one was built: make one to hold it.
                generator = np.random.Generator(np.random.PCG64())
                setattr(layer, name, generator)
            generator.bit_generator.state = _plain(state)
    return True


def _plain(state: Any) -> Any:
    """Checkpoint loading turns ints into tensors only for arrays; keep dicts of ints as is."""
    if isinstance(state, dict):
        return {k: _plain(v) for k, v in state.items()}
    return state.item() if hasattr(state, "item") and getattr(state, "ndim", 1) == 0 else state

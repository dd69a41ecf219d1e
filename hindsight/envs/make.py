"""Build single and vector envs from a gymnasium id or a `module:Class` entry point."""

from __future__ import annotations

import contextlib
import importlib
import io
import warnings
from collections.abc import Callable
from typing import Any

import gymnasium as gym

_registered = False


def _register_builtin() -> None:
    """Make gymnasium-robotics ids (FetchReach-v4, ...) known, once, quietly."""
    global _registered
    if _registered:
        return
    # gymnasium-robotics prints a notice about Adroit envs at import; keep our output clean.
    with (
        warnings.catch_warnings(),
        contextlib.redirect_stdout(io.StringIO()),
        contextlib.redirect_stderr(io.StringIO()),
    ):
        warnings.simplefilter("ignore")
        import gymnasium_robotics

        gym.register_envs(gymnasium_robotics)
    # Our own goal envs; entry points are strings so async workers can rebuild them.
    gym.register("BitFlipping-v0", entry_point="hindsight.envs.bitflip:BitFlippingEnv")
    gym.register(
        "MountainCarGoal-v0",
        entry_point="hindsight.envs.mountain_car:mountain_car_goal",
        max_episode_steps=200,
    )
    gym.register(
        "MountainCarContinuousGoal-v0",
        entry_point="hindsight.envs.mountain_car:mountain_car_continuous_goal",
        max_episode_steps=999,
    )
    _registered = True


def make_env(env_id: str, env_kwargs: dict[str, Any] | None = None, **make_kwargs: Any) -> gym.Env:
    """One env. `env_id` is a registered id or `package.module:ClassName`."""
    _register_builtin()
    kwargs = dict(env_kwargs or {})
    if ":" in env_id and env_id not in gym.registry:
        module_name, _, class_name = env_id.partition(":")
        try:
            cls = getattr(importlib.import_module(module_name), class_name)
        except (ImportError, AttributeError) as exc:
            raise ValueError(
                f"cannot load env entry point {env_id!r} ({exc}); give a registered gymnasium "
                "id or 'package.module:ClassName' importable from the current environment"
            ) from exc
        return cls(**kwargs)
    if env_id not in gym.registry:
        raise ValueError(
            f"unknown env id {env_id!r}: not registered with gymnasium. Give a registered id "
            "(e.g. FetchReach-v4) or a 'package.module:ClassName' entry point"
        )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return gym.make(env_id, **kwargs, **make_kwargs)


def make_vector_env(
    env_id: str,
    num_envs: int,
    env_kwargs: dict[str, Any] | None = None,
    mode: str = "sync",
    single_goal: bool = False,
) -> gym.vector.VectorEnv:
    """`num_envs` copies in one vector env; autoreset is never relied on (we reset per batch).

    `single_goal` wraps each copy in `SingleGoal` (the same desired goal every episode)."""
    from hindsight.envs.single_goal import SingleGoal

    def one() -> gym.Env:
        env = make_env(env_id, env_kwargs)
        return SingleGoal(env) if single_goal else env

    fns: list[Callable[[], gym.Env]] = [one] * num_envs
    if mode == "async":
        return gym.vector.AsyncVectorEnv(fns)
    return gym.vector.SyncVectorEnv(fns)

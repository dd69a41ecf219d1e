"""Build single and vector envs from a gymnasium id or a `module:Class` entry point."""

from __future__ import annotations

import contextlib
import importlib
import importlib.util
import inspect
import io
import os
import sys
import types
import warnings
from collections.abc import Callable
from typing import Any

import gymnasium as gym
from gymnasium.envs.registration import load_env_creator

from hindsight.envs.checks import GoalEnvInfo
from hindsight.envs.goal_env import FlatGoalEnv
from hindsight.envs.robot_obs import cache_joint_reads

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
    gym.register(
        "ReacherGoal-v0",
        entry_point="hindsight.envs.reacher:reacher_goal",
        max_episode_steps=50,
    )
    _registered = True


def make_env(env_id: str, env_kwargs: dict[str, Any] | None = None, **make_kwargs: Any) -> gym.Env:
    """One env. `env_id` is a registered id, `module:EnvId` (imports the module, which
    registers the id, then makes it, as gymnasium.make does) or `package.module:ClassName`.

    Bad ids and env_kwargs the env does not take raise a one-line ValueError."""
    _register_builtin()
    kwargs = dict(env_kwargs or {})
    if ":" in env_id and env_id not in gym.registry:
        env = _from_entry_point(env_id, kwargs, make_kwargs)
    elif env_id in gym.registry:
        env = _make_registered(env_id, kwargs, make_kwargs)
    else:
        if "." in env_id and importlib.util.find_spec(env_id.split(".")[0]) is not None:
            raise ValueError(
                f"env id {env_id!r} looks like a module, not an env: give "
                f"'{env_id}:ClassName' or '{env_id}:EnvId'"
            )
        raise ValueError(
            f"unknown env id {env_id!r}: not registered with gymnasium. Give a registered id "
            "(e.g. FetchReach-v4), 'module:EnvId' or a 'package.module:ClassName' entry point"
        )
    check_env_object(env_id, env)
    cache_joint_reads(env.unwrapped)  # same observations, 1.3x faster Fetch steps
    return env


def check_env_object(env_id: str, env: Any) -> None:
    """What `env_id` built must be an env with its spaces set, or the user is told which."""
    missing = [m for m in ("reset", "step") if not callable(getattr(env, m, None))]
    if missing:
        raise ValueError(
            f"env {env_id!r} built a {type(env).__name__}, which is not an env (no "
            f"{' or '.join(missing)} method): give a gymnasium.Env class or a registered env id"
        )
    spaces = [s for s in ("observation_space", "action_space") if not hasattr(env, s)]
    if spaces:
        raise ValueError(
            f"env {env_id!r} ({type(env).__name__}) has no {' and no '.join(spaces)}: set "
            "them in its __init__ (a Dict observation space with observation, achieved_goal "
            "and desired_goal, and the action space)"
        )


def _from_entry_point(env_id: str, kwargs: dict[str, Any], make_kwargs: dict[str, Any]) -> gym.Env:
    """`module:EnvId` (the module registers the id) or `module:ClassName` (any callable)."""
    module_name, _, name = env_id.partition(":")
    try:
        module = import_env_module(module_name)
    except ImportError as exc:
        raise ValueError(
            f"cannot import {module_name!r} of env entry point {env_id!r} ({exc}); run from "
            "the folder that holds it, or make it importable (PYTHONPATH=. or "
            "PYTHONPATH=/path/to/its/folder, or pip install it)"
        ) from exc
    if name in gym.registry:
        return _make_registered(name, kwargs, make_kwargs)
    target = getattr(module, name, None)
    if target is None:
        raise ValueError(
            f"{module_name!r} has no env class and registers no env id {name!r}; give "
            f"'{module_name}:ClassName' or '{module_name}:EnvId'"
        )
    if isinstance(target, types.ModuleType) or not callable(target):
        kind = "a module" if isinstance(target, types.ModuleType) else "not callable"
        raise ValueError(
            f"env entry point {env_id!r} names {kind}, not an env class; give "
            f"'{target.__name__ if isinstance(target, types.ModuleType) else module_name}"
            ":ClassName' for a class inside it"
        )
    return _construct(env_id, target, kwargs)


def import_env_module(module_name: str) -> types.ModuleType:
    """Import an entry point's module; the current directory is searched too, as `python
    script.py` would for a script there (the `hindsight` command itself lives elsewhere, so
    a user's myenv.py beside them was not found). It goes last on sys.path, so a local file
    never shadows an installed package."""
    try:
        return _import(module_name)
    except ModuleNotFoundError as exc:
        top = module_name.split(".")[0]
        cwd = os.getcwd()
        if exc.name != top or cwd in sys.path or not _in_folder(cwd, top):
            raise
        sys.path.append(cwd)  # kept: the module may import its neighbours later
        return _import(module_name)


def _import(module_name: str) -> types.ModuleType:
    """importlib's import, with a module that cannot run named as refused input."""
    try:
        return importlib.import_module(module_name)
    except SyntaxError as exc:
        raise ValueError(
            f"env module {module_name!r} has a syntax error ({exc.msg}, {exc.filename} line "
            f"{exc.lineno}): fix it and run again"
        ) from None
    except SystemExit as exc:
        raise ValueError(
            f"importing env module {module_name!r} called sys.exit({exc.code}): a module "
            "that defines an env must not exit on import (put its script part under "
            "if __name__ == '__main__':)"
        ) from None


def _in_folder(folder: str, top: str) -> bool:
    """Whether `folder` holds the module or package `top`."""
    path = os.path.join(folder, top)
    return os.path.isfile(path + ".py") or os.path.isdir(path)


def _make_registered(env_id: str, kwargs: dict[str, Any], make_kwargs: dict[str, Any]) -> gym.Env:
    entry = gym.spec(env_id).entry_point
    creator = load_env_creator(entry) if isinstance(entry, str) else entry
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return _construct(env_id, lambda **kw: gym.make(env_id, **kw), kwargs, creator, make_kwargs)


def _construct(
    env_id: str,
    build: Callable[..., gym.Env],
    kwargs: dict[str, Any],
    creator: Any = None,
    make_kwargs: dict[str, Any] | None = None,
) -> gym.Env:
    """Call `build(**kwargs)`; a TypeError (unknown or wrong-typed keyword) becomes one line
    that lists the keywords the env's constructor accepts."""
    accepted, open_ended = accepted_keywords(creator or build)
    unknown = sorted(set(kwargs) - set(accepted) - set(_MAKE_KEYWORDS))
    if unknown and not open_ended:
        raise ValueError(
            f"env {env_id} does not take env_kwargs {', '.join(map(repr, unknown))}; it accepts: "
            f"{', '.join(accepted) or 'no keywords'}"
        )
    try:
        return build(**kwargs, **(make_kwargs or {}))
    except TypeError as exc:
        reason = str(exc).split(" was raised from the environment creator")[0]
        raise ValueError(
            f"env {env_id} rejected env_kwargs {kwargs} (TypeError: {reason}); it accepts: "
            f"{', '.join(accepted) or 'no keywords'}"
        ) from exc


_MAKE_KEYWORDS = ("max_episode_steps", "disable_env_checker", "render_mode")
"""Keywords gymnasium.make takes itself."""


def accepted_keywords(target: Any) -> tuple[list[str], bool]:
    """(keyword names, whether more may pass through a **kwargs that cannot be followed).

    For a class, **kwargs are followed up the __init__ methods of its MRO (gymnasium-robotics
    envs pass them on to their base classes) until one takes no **kwargs."""
    if isinstance(target, type):
        chain = [
            vars(c)["__init__"] for c in target.__mro__ if c is not object and "__init__" in vars(c)
        ]
    else:
        chain = [target]
    names: list[str] = []
    for fn in chain:
        try:
            params = list(inspect.signature(fn).parameters.values())
        except (TypeError, ValueError):
            return names, True
        names += [
            p.name
            for p in params
            if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
            and p.name != "self"
            and p.name not in names
        ]
        if not any(p.kind == p.VAR_KEYWORD for p in params):
            return names, False
    return names, not isinstance(target, type)


def make_vector_env(
    env_id: str,
    num_envs: int,
    env_kwargs: dict[str, Any] | None = None,
    mode: str = "sync",
    single_goal: bool = False,
    info: GoalEnvInfo | None = None,
    grasp_start: float = 0.0,
) -> gym.vector.VectorEnv:
    """`num_envs` copies in one vector env; autoreset is never relied on (we reset per batch).

    Each copy is a `FlatGoalEnv`: flat float32 entries and `info["is_success"]` from the
    success source in `info` (None: found per step). `single_goal` wraps each raw copy in
    `SingleGoal` first (the same desired goal every episode), and a `grasp_start` above 0 in
    `GraspStart` before that (that share of episodes starts with the box in the gripper)."""
    from hindsight.envs.grasp_start import GraspStart
    from hindsight.envs.single_goal import SingleGoal

    source = None if info is None else info.success_source
    success_reward = None if info is None else info.success_reward
    layout = "rows" if info is None else info.goal_layout

    def one() -> gym.Env:
        env = make_env(env_id, env_kwargs)
        if grasp_start > 0.0:
            env = GraspStart(env, grasp_start)
        return FlatGoalEnv(SingleGoal(env) if single_goal else env, source, success_reward, layout)

    fns: list[Callable[[], gym.Env]] = [one] * num_envs
    if mode == "async":
        return gym.vector.AsyncVectorEnv(fns)
    return gym.vector.SyncVectorEnv(fns)

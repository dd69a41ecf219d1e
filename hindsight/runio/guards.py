"""Cheap checks that stop a run at the first non-finite number, naming what and when.

A NaN observation, a NaN from `compute_reward` or a diverging learner (a huge learning rate)
would otherwise train on to the end with NaN weights and exit 0. The trainer calls these on
each episode batch, each update and once per cycle; `save_checkpoint` calls
`check_finite_state`, so a checkpoint with non-finite weights is never written and the last
good one stays in place.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np


class NonFiniteError(RuntimeError):
    """A NaN or infinity reached training; the message names its source and env step."""


def check_episodes(episodes: Any, env_steps: int) -> None:
    """Observations, goals and actions of a collected batch (fields of `EpisodeBatch`,
    [E, T(+1), dim]); `env_steps` counts the steps taken before this batch."""
    for name in ("observation", "achieved_goal", "desired_goal", "action"):
        values = np.asarray(getattr(episodes, name))
        bad = ~np.isfinite(values)
        if bad.any():
            env, t = (int(i) for i in np.argwhere(bad)[0][:2])
            step = env_steps + t * values.shape[0]
            source = "the policy" if name == "action" else "the env"
            raise NonFiniteError(
                f"non-finite {name} from {source} at env step {step} (env {env}, episode step "
                f"{t}): {_fix(name)}"
            )


def check_returns(stats: Any, env_steps: int, phase: str) -> None:
    """The rewards the env's own `step` returned, summed per episode (`RolloutStats`)."""
    returns = np.asarray(stats.returns)
    if not np.isfinite(returns).all():
        env = int(np.argwhere(~np.isfinite(returns))[0][0])
        raise NonFiniteError(
            f"non-finite reward from the env's step during {phase} at env step {env_steps} "
            f"(env {env}, episode return {returns[env]}): {_fix('step')}"
        )


def check_update(batch: Any, metrics: Mapping[str, float], env_steps: int) -> None:
    """The rewards of a sampled `TransitionBatch` and the losses of the update made with it."""
    if not np.isfinite(batch.reward).all():
        raise NonFiniteError(
            f"non-finite reward from compute_reward at env step {env_steps}: {_fix('reward')}"
        )
    for key, value in metrics.items():
        if not np.isfinite(value):
            raise NonFiniteError(
                f"non-finite {key} ({value}) at env step {env_steps}: {_fix('learner')}"
            )


def check_learner(learner: Any, env_steps: int) -> None:
    """Every weight, optimiser moment and normaliser statistic (`learner.state_dict()`)."""
    check_finite_state(learner.state_dict(), f"at env step {env_steps}")


def check_finite_state(state: Any, when: str) -> None:
    import torch

    for key, value in _leaves(state, ""):
        if not bool(
            torch.isfinite(value).all() if torch.is_tensor(value) else np.isfinite(value).all()
        ):
            raise NonFiniteError(f"non-finite values in {key} {when}: {_fix('learner')}")


def _leaves(node: Any, prefix: str) -> Iterator[tuple[str, Any]]:
    """Floating tensors and arrays in nested dicts and lists, with dotted names (torch is
    imported lazily so the CLI can catch NonFiniteError without loading it)."""
    if isinstance(node, Mapping):
        for key, value in node.items():
            yield from _leaves(value, f"{prefix}.{key}" if prefix else str(key))
    elif isinstance(node, (list, tuple)):
        for i, value in enumerate(node):
            yield from _leaves(value, f"{prefix}[{i}]")
    elif _is_float_array(node):
        yield prefix, node


def _is_float_array(node: Any) -> bool:
    import torch

    if torch.is_tensor(node):
        return node.is_floating_point()
    return isinstance(node, np.ndarray) and np.issubdtype(node.dtype, np.floating)


def _fix(source: str) -> str:
    stop = "training stopped and the last good checkpoint is kept"
    if source == "reward":
        return f"{stop}; make compute_reward return finite rewards for every goal pair"
    if source == "learner":
        return f"{stop}; the learner diverged: lower the learning rates or check the rewards"
    if source == "step":
        return f"{stop}; make the env's step (and compute_reward if step uses it) finite"
    if source == "action":
        return f"{stop}; the policy produced NaN actions: lower the learning rates"
    return f"{stop}; make the env return finite observations and goals"

"""Trained policies, loaded from a run directory; acting needs no env and no reward function."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch

from hindsight.algos.factory import build_learner
from hindsight.config import TrainConfig, with_overrides
from hindsight.device import usable_device
from hindsight.envs import inspect_goal_env, make_env, make_vector_env
from hindsight.envs.spaces import codec_for, space_from_spec
from hindsight.replay.vector_reward import build_vector_reward
from hindsight.runio.checkpoint import CheckpointError, env_info_from_dict, load_checkpoint
from hindsight.runio.rundir import crash_point
from hindsight.training.rollout import evaluate
from hindsight.types import Actor, EpisodicActor, GoalEnvInfo, RolloutStats


class Policy:
    """The deterministic policy of a run: `act(obs)` for one of the env's own observation
    dicts or a batch of them ([B, ...] per entry), encoded as training encoded them (Discrete
    goals one-hot, Box entries of any shape and dtype flattened; `envs.spaces`).

    A policy with memory (encoder.stack, encoder.kind=gru) remembers the rows it has acted
    on: call `reset()` when episodes start (a changed number of rows also starts over)."""

    def __init__(self, config: TrainConfig, env_info: GoalEnvInfo, actor: Actor) -> None:
        self.config = config
        self.env_info = env_info
        self.actor = actor
        self._rows = 1
        """Rows of the last `act` call (what `reset()` with no mask restarts)."""
        specs = env_info.entry_spaces or {}
        self.spaces = {key: space_from_spec(spec) for key, spec in specs.items()}
        """The env's own space of each observation entry; empty for checkpoints that predate
        recording them (their observations must come flat, as training stored them)."""
        self._codecs = {key: codec_for(space, key) for key, space in self.spaces.items()}

    def reset(self, mask: np.ndarray | None = None) -> None:
        """New episodes start in the rows of `mask` [B] (all rows when None)."""
        if isinstance(self.actor, EpisodicActor):
            rows = np.ones(self._rows, np.bool_) if mask is None else np.asarray(mask, np.bool_)
            self.actor.begin_episodes(rows)

    def act(self, obs: dict[str, Any]) -> np.ndarray:
        """Actions in the env's format for `obs`: [action_dim] (an int for Discrete actions)
        for one observation, [B, action_dim] ([B] ints) for a batch."""
        if not isinstance(obs, Mapping):
            shape = f" of shape {np.shape(obs)}" if hasattr(obs, "shape") else ""
            raise TypeError(
                f"policy.act takes the env's observation dict (its 'observation' and "
                f"'desired_goal' entries), not a {type(obs).__name__}{shape}: pass the "
                "observation as env.reset() and env.step() return it"
            )
        missing = [key for key in ("observation", "desired_goal") if key not in obs]
        if missing:
            raise ValueError(
                f"policy.act's observation has no {' and no '.join(map(repr, missing))} entry "
                f"(it has {sorted(obs)}): pass the env's own observation dict"
            )
        flat = self.flatten({key: obs[key] for key in ("observation", "desired_goal")})
        observation, goal = flat["observation"], flat["desired_goal"]
        single = observation.ndim == 1
        self._rows = np.atleast_2d(observation).shape[0]
        u = self.actor.act(np.atleast_2d(observation), np.atleast_2d(goal))
        action = self.env_info.action_to_env(u)
        if self.env_info.discrete_actions is not None:
            action = action.reshape(-1).astype(np.int64)
        return action[0] if single else action

    def flatten(self, obs: dict[str, Any]) -> dict[str, np.ndarray]:
        """The entries of `obs` (the env's own values) as the flat float32 vectors training
        stored, [dim] for one observation or [B, dim] for a batch."""
        return {key: self._flat(key, value) for key, value in obs.items()}

    def _flat(self, key: str, value: Any) -> np.ndarray:
        x = np.asarray(value)
        dim = self.env_info.goal_dim if key != "observation" else self.env_info.obs_dim
        if key not in self._codecs:  # no recorded space: flat already, or refused here
            if x.ndim not in (1, 2) or x.shape[-1] != dim:
                raise ValueError(
                    f"obs[{key!r}] has shape {x.shape}, not [{dim}] or [B, {dim}]: this "
                    "checkpoint predates recorded observation spaces, so pass the flat float32 "
                    "observations training stored (hindsight.envs.FlatGoalEnv), or retrain"
                )
            return x.astype(np.float32)
        shape = self.spaces[key].shape or ()
        lead = x.ndim - len(shape)
        if lead not in (0, 1) or x.shape[lead:] != shape:
            raise ValueError(
                f"obs[{key!r}] has shape {x.shape} but the env's {key} space is "
                f"{self.spaces[key]}: pass the env's own observation (shape {shape}) or a "
                f"batch of them (shape [B, *{shape}])"
            )
        return self._codecs[key].encode(x)


def load(run_dir: str | Path) -> Policy:
    data = load_checkpoint(run_dir)
    try:
        saved = data["config"]  # a run trained on a GPU loads on a machine without one
        config = with_overrides(saved, {"device": usable_device(saved.get("device", "cpu"))})
        env_info = env_info_from_dict(data["env_info"])
        _, reward_dim = build_vector_reward(config.replay, env_info.goal_dim)
        learner = build_learner(config, env_info, reward_dim=reward_dim)
        learner.load_state_dict(data["learner"])
    except (KeyError, TypeError, ValueError, RuntimeError) as exc:
        raise CheckpointError(
            f"checkpoint in {run_dir} does not match this hindsight version or its config "
            f"({type(exc).__name__}: {exc})"
        ) from exc
    return Policy(config, env_info, learner.policy())


def evaluate_run(run_dir: str | Path, episodes: int, seed: int) -> RolloutStats:
    policy = load(run_dir)
    cfg = policy.config
    torch.set_num_threads(cfg.torch_threads)
    probe = make_env(cfg.env_id, cfg.env_kwargs)
    try:
        inspect_goal_env(probe, cfg.horizon, cfg.reward_range, cfg.terminate_on_success)
    finally:
        probe.close()
    envs = make_vector_env(
        cfg.env_id,
        min(cfg.num_envs, episodes),
        cfg.env_kwargs,
        single_goal=cfg.single_goal,
        info=policy.env_info,
    )
    rng = np.random.default_rng(seed)
    crash_point("eval")  # start-up done: the episodes begin
    try:
        return evaluate(envs, policy.actor, policy.env_info, episodes, rng, seed=seed)
    finally:
        envs.close()

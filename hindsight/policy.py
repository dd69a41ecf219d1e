"""Trained policies, loaded from a run directory; acting needs no env and no reward function."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch

from hindsight.checkpoint import CheckpointError, load_checkpoint
from hindsight.config import TrainConfig
from hindsight.envs import GoalEnvInfo, inspect_goal_env, make_env, make_vector_env
from hindsight.rollout import RolloutStats


class Policy:
    """The deterministic policy of a run: `act(obs_dict)` for one observation or a batch."""

    def __init__(self, config: TrainConfig, env_info: GoalEnvInfo, learner: Any) -> None:
        self.config = config
        self.env_info = env_info
        self.learner = learner
        self._rng = np.random.default_rng(0)

    def act(self, obs: dict[str, Any]) -> np.ndarray:
        observation = np.asarray(obs["observation"], np.float32)
        goal = np.asarray(obs["desired_goal"], np.float32)
        single = observation.ndim == 1
        action = self.learner.act(np.atleast_2d(observation), np.atleast_2d(goal), False, self._rng)
        if self.env_info.discrete_actions is not None:
            action = action.reshape(-1).astype(np.int64)
        return action[0] if single else action


def load(run_dir: str | Path) -> Policy:
    from hindsight.train import build_learner

    data = load_checkpoint(run_dir)
    try:
        config = TrainConfig.from_dict(data["config"])
        raw = dict(data["env_info"])
        raw["action_low"] = np.asarray(raw["action_low"], np.float32)
        raw["action_high"] = np.asarray(raw["action_high"], np.float32)
        if raw.get("reward_range") is not None:
            raw["reward_range"] = tuple(float(v) for v in raw["reward_range"])
        env_info = GoalEnvInfo(**raw)
        learner = build_learner(config, env_info)
        learner.load_state_dict(data["learner"])
    except (KeyError, TypeError, ValueError, RuntimeError) as exc:
        raise CheckpointError(
            f"checkpoint in {run_dir} does not match this hindsight version or its config "
            f"({type(exc).__name__}: {exc})"
        ) from exc
    return Policy(config, env_info, learner)


def evaluate_run(run_dir: str | Path, episodes: int, seed: int) -> RolloutStats:
    from hindsight.train import evaluate

    policy = load(run_dir)
    cfg = policy.config
    torch.set_num_threads(cfg.torch_threads)
    inspect_goal_env(
        make_env(cfg.env_id, cfg.env_kwargs),
        cfg.horizon,
        cfg.reward_range,
        cfg.terminate_on_success,
    )
    envs = make_vector_env(
        cfg.env_id,
        min(cfg.num_envs, episodes),
        cfg.env_kwargs,
        single_goal=cfg.single_goal,
        info=policy.env_info,
    )
    return evaluate(
        envs, policy.learner, policy.env_info, episodes, np.random.default_rng(seed), seed=seed
    )

"""Collect whole episodes from a gymnasium vector env with an actor, and evaluate one.

The rollout never updates networks: it asks an `Acting` policy (a learner's `Actor`, or a
scripted one), through an `Exploration` when exploring, for actions and returns an
`EpisodeBatch`. All envs are reset together and stepped for T steps; an env whose episode ends
early is masked out for the rest of the batch, so gymnasium's autoreset output after it is
never stored. An episode ends early when it terminates (e.g. on success) or when the env's own
time limit truncates it (a horizon above that limit): a truncated episode is stored with its
real length and terminated False. An episode still going at T is cut there, also as truncation.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from hindsight.runio import stopping
from hindsight.types import (
    Acting,
    EpisodeBatch,
    EpisodicActor,
    Exploration,
    GoalEnvInfo,
    RolloutStats,
)


def collect_episodes(
    envs: gym.vector.VectorEnv,
    actor: Acting,
    env_info: GoalEnvInfo,
    exploration: Exploration | None,
    rng: np.random.Generator,
    seed: int | None = None,
) -> tuple[EpisodeBatch, RolloutStats]:
    """One episode per env; deterministic when `exploration` is None. Shapes follow
    `EpisodeBatch`; stored actions are in env units."""
    E, T = envs.num_envs, env_info.horizon
    obs, _ = envs.reset(seed=seed)
    if isinstance(actor, EpisodicActor):
        actor.begin_episodes(np.ones(E, np.bool_))
    if exploration is not None:
        exploration.reset(np.ones(E, np.bool_))
    step_rewards = np.zeros((E, T), np.float32)  # the env's own, for replay's reward check
    batch = EpisodeBatch(
        observation=np.zeros((E, T + 1, env_info.obs_dim), np.float32),
        achieved_goal=np.zeros((E, T + 1, env_info.goal_dim), np.float32),
        desired_goal=np.zeros((E, T, env_info.goal_dim), np.float32),
        action=np.zeros((E, T, env_info.action_dim), np.float32),
        success=np.zeros((E, T), np.float32),
        terminated=np.zeros((E, T), np.bool_),
        length=np.full(E, T, np.int64),
        reward=step_rewards,
    )
    batch.observation[:, 0] = obs["observation"]
    batch.achieved_goal[:, 0] = obs["achieved_goal"]
    returns = np.zeros(E)
    alive = np.ones(E, np.bool_)
    for t in range(T):
        stopping.exit_if_overdue()  # a stop asked long ago: a thousand envs step slowly
        if exploration is None:
            u = actor.act(obs["observation"], obs["desired_goal"])
        else:
            u = exploration.select(actor, obs["observation"], obs["desired_goal"], rng)
        action = env_info.action_to_env(u)
        batch.desired_goal[:, t] = obs["desired_goal"]
        batch.action[:, t] = action.reshape(E, -1)
        obs, reward, terminated, truncated, info = envs.step(_to_env(action, env_info))
        # Rows of envs that already ended keep their last values (padding, never sampled).
        keep = alive[:, None]
        batch.observation[:, t + 1] = np.where(keep, obs["observation"], batch.observation[:, t])
        batch.achieved_goal[:, t + 1] = np.where(
            keep, obs["achieved_goal"], batch.achieved_goal[:, t]
        )
        batch.success[:, t] = np.where(alive, _success(info, E), batch.success[:, t - 1])
        batch.terminated[:, t] = terminated & alive
        step_rewards[:, t] = np.where(alive, reward, 0.0)
        returns += np.where(alive, reward, 0.0)
        ended = alive & (terminated | truncated)
        batch.length[ended] = t + 1
        alive &= ~ended
        if not alive.any():
            break
    final_success = batch.success[np.arange(E), batch.length - 1]
    return batch, RolloutStats(final_success, returns, batch.length.copy())


def evaluate(
    envs: gym.vector.VectorEnv,
    actor: Acting,
    env_info: GoalEnvInfo,
    episodes: int,
    rng: np.random.Generator,
    seed: int | None = None,
) -> RolloutStats:
    """`episodes` deterministic episodes, in rounds of `envs.num_envs`; success at the end."""
    parts: list[RolloutStats] = []
    while sum(len(p.success) for p in parts) < episodes:
        parts.append(collect_episodes(envs, actor, env_info, None, rng, seed)[1])
        seed = None
    return RolloutStats.concat(parts, episodes)


def _to_env(action: np.ndarray, env_info: GoalEnvInfo) -> np.ndarray:
    if env_info.discrete_actions is not None:
        return action.reshape(-1).astype(np.int64)
    return action


def _success(info: dict, num_envs: int) -> np.ndarray:
    """info["is_success"], which `FlatGoalEnv` writes from the env's own success source."""
    if "is_success" not in info:
        raise KeyError(
            "step info has no 'is_success': build the vector env with make_vector_env, whose "
            "FlatGoalEnv writes it from the env's success source"
        )
    return np.asarray(info["is_success"], np.float32).reshape(num_envs)

"""HER replay as a component: storage and a HER sampler for your own training loop.

    replay = hindsight.her_replay(env, strategy="future", k=4)
    replay.add_episode(observations, actions, infos)   # the env's own observations
    batch = replay.sample(256)                          # numpy TransitionBatch
    tensors = replay.sample_torch(256)                  # the same fields as torch tensors

`her_replay` runs the start-up checks `hindsight train` runs on the env (dict observations,
a vectorised `compute_reward`, the reward range, the success source, the termination rule)
and builds the storage and sampler `train` would build, with every option beyond strategy,
k, gamma and capacity at the config's defaults. This API is stable: what is named here keeps
its meaning across minor versions (`CHANGELOG.md` lists any change).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from hindsight.config import HerConfig, TrainConfig
from hindsight.config.fields import resolve_discount
from hindsight.envs.checks import inspect_goal_env
from hindsight.envs.goal_env import FlatGoalEnv
from hindsight.goal_functions import on_flat_goals
from hindsight.replay import EpisodeStorage, HerSampler
from hindsight.replay.rewards import step_reward
from hindsight.replay.termination import rule_for_env
from hindsight.training.parts import build_sampler
from hindsight.types import EpisodeBatch, GoalEnvInfo, TransitionBatch


@dataclass(frozen=True)
class TensorBatch:
    """A sampled minibatch as torch tensors, B rows. The TD target of a goal-conditioned
    critic is `reward + discount * Q(next_observation, goal, pi(next_observation, goal))`:
    `discount` is gamma, or 0 where the goal's episode ended (never at a time limit)."""

    observation: torch.Tensor  # [B, obs_dim]
    goal: torch.Tensor  # [B, goal_dim]: the desired goal, relabeled or not
    action: torch.Tensor  # [B, action_dim], in env units as stored
    reward: torch.Tensor  # [B], recomputed by the env's compute_reward for `goal`
    next_observation: torch.Tensor  # [B, obs_dim]
    discount: torch.Tensor  # [B]
    terminated: torch.Tensor  # [B] bool
    relabeled: torch.Tensor  # [B] bool: `goal` is a hindsight goal


class HerReplay:
    """Episode storage and a HER sampler for one goal env; build it with `her_replay`.

    `info` is what the start-up checks found (`obs_dim`, `goal_dim`, `action_dim`, `horizon`,
    the reward range); `gamma` the discount the sampled batches carry."""

    def __init__(
        self,
        goal_env: FlatGoalEnv,
        info: GoalEnvInfo,
        storage: EpisodeStorage,
        sampler: HerSampler,
        gamma: float,
        rng: np.random.Generator,
    ) -> None:
        self.goal_env = goal_env
        self.info = info
        self.storage = storage
        self.sampler = sampler
        self.gamma = gamma
        self.rng = rng

    def __len__(self) -> int:
        """Transitions stored."""
        return int(self.storage.length[: self.storage.size].sum())

    def encode(self, observation: dict[str, Any]) -> dict[str, np.ndarray]:
        """One env observation as replay holds it: flat float32 `observation`,
        `achieved_goal` and `desired_goal` (what a policy trained on its batches acts on)."""
        return self.goal_env.encode(observation)

    def add_episode(
        self,
        observations: Sequence[dict[str, Any]],
        actions: Sequence[Any] | np.ndarray,
        infos: Sequence[dict[str, Any]] | None = None,
        terminated: bool = False,
    ) -> None:
        """Store one episode: the L+1 observations from `reset` and every `step`, the L
        actions taken (env units) and, if given, the L step infos (success is read from
        them as `train` reads it). `terminated`: the env ended the episode (not a time
        limit). Episodes longer than the horizon are refused."""
        length = len(actions)
        if len(observations) != length + 1:
            raise ValueError(f"{length} actions need {length + 1} observations")
        if not 1 <= length <= self.info.horizon:
            raise ValueError(f"an episode has 1..{self.info.horizon} steps, got {length}")
        flat = [self.encode(o) for o in observations]
        entries = {key: np.stack([f[key] for f in flat]) for key in flat[0]}
        self.add(self._episode_batch(entries, np.asarray(actions), infos, terminated))

    def add(self, episodes: EpisodeBatch) -> None:
        """Store whole episodes already in the storage layout (`EpisodeBatch`, flat goals)."""
        rows = self.storage.add(episodes)
        self.sampler.added(self.storage, rows)

    def sample(self, batch_size: int, rng: np.random.Generator | None = None) -> TransitionBatch:
        """A relabeled minibatch of numpy arrays; draws from `rng` or the replay's own."""
        return self.sampler.sample(self.storage, batch_size, rng or self.rng)

    def sample_torch(
        self,
        batch_size: int,
        device: str | torch.device = "cpu",
        rng: np.random.Generator | None = None,
    ) -> TensorBatch:
        """`sample` as float32 tensors (bool flags) on `device`."""
        batch = self.sample(batch_size, rng)
        return TensorBatch(
            **{
                f.name: torch.as_tensor(getattr(batch, f.name), device=device)
                for f in fields(TensorBatch)
            }
        )

    def _episode_batch(
        self,
        entries: dict[str, np.ndarray],
        actions: np.ndarray,
        infos: Sequence[dict[str, Any]] | None,
        terminated: bool,
    ) -> EpisodeBatch:
        """One episode padded to the horizon (padding repeats the last row; never sampled)."""
        T, length = self.info.horizon, actions.shape[0]

        def padded(rows: np.ndarray, size: int) -> np.ndarray:
            rows = rows.reshape(rows.shape[0], -1).astype(np.float32)
            return np.concatenate([rows, np.repeat(rows[-1:], size - rows.shape[0], 0)])[None]

        success = np.asarray(self._success(entries, infos), np.float32)
        ended = np.zeros((1, T), np.bool_)
        ended[0, length - 1] = terminated
        return EpisodeBatch(
            observation=padded(entries["observation"], T + 1),
            achieved_goal=padded(entries["achieved_goal"], T + 1),
            desired_goal=padded(entries["desired_goal"][:length], T),
            action=padded(actions, T),
            success=padded(success[:, None], T)[..., 0],
            terminated=ended,
            length=np.array([length], np.int64),
        )

    def _success(
        self, entries: dict[str, np.ndarray], infos: Sequence[dict[str, Any]] | None
    ) -> np.ndarray:
        """[L] success after each step: the info key start-up found, else the sparse
        reward's success value (a shaped reward without infos counts as no success)."""
        source = self.info.success_source
        if infos is not None and source != "reward":
            return np.array([float(np.asarray(i.get(source, 0.0)).reshape(-1)[0]) for i in infos])
        achieved, desired = entries["achieved_goal"][1:], entries["desired_goal"][:-1]
        if self.info.success_reward is None:
            return np.zeros(achieved.shape[0])
        return self.goal_env.reached(achieved, desired).astype(np.float64)


def her_replay(
    env: gym.Env,
    strategy: str = "future",
    k: float = 4.0,
    gamma: float | None = None,
    capacity: int = 1_000_000,
    horizon: int | None = None,
    seed: int = 0,
) -> HerReplay:
    """Storage and a HER sampler for `env`, as `hindsight train` builds them.

    `strategy`: future, final, episode, random or none; `k`: relabeled goals per real one
    (relabel probability k / (k + 1)); `gamma`: the discount in sampled batches, None for
    1 - 1/T; `capacity`: transitions kept (whole episodes, oldest overwritten first);
    `horizon`: the episode length T for an env without a time limit; `seed`: the sampling
    generator. The checks reset and step `env` once; reset it before you collect. Raises
    `EnvSpecError` with the fix for an env HER cannot train on."""
    info = inspect_goal_env(env, horizon)
    goal_env = FlatGoalEnv(env, info.success_source, info.success_reward, info.goal_layout)
    config = TrainConfig(her=HerConfig(strategy=strategy, replay_k=k))  # type: ignore[arg-type]
    T = info.horizon
    discount = resolve_discount(gamma, T)
    reward = step_reward(on_flat_goals(goal_env, goal_env.env_reward))
    sampler = build_sampler(config, reward, rule_for_env(goal_env, info), discount, updates=1)
    storage = EpisodeStorage(max(capacity // T, 1), T, info.obs_dim, info.goal_dim, info.action_dim)
    return HerReplay(goal_env, info, storage, sampler, discount, np.random.default_rng(seed))

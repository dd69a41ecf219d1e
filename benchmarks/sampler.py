"""Microseconds per relabeled minibatch (future, k=4) from a full FetchPush-sized storage,
ours against Stable-Baselines3's HerReplayBuffer.sample on the same data, in one run.

    pip install -e '.[bench]' && python -m benchmarks.sampler

SB3 returns torch tensors, so "ours" includes turning every field into a tensor; the bare
numpy figure is reported too. Needs stable-baselines3 (a benchmark-only extra).

    python -m benchmarks.sampler --options

times the replay options instead (ours only, no SB3 needed), each as a ratio to
the plain sampler measured in the same interleaved rounds: n-step windows, lambda windows,
per-dimension rewards, and prioritised replay (sum-tree draw plus the priority update that
follows every learner step). Writes results/sampler_options.json.
"""

from __future__ import annotations

import argparse
from functools import partial

import numpy as np
import torch

from benchmarks.common import time_per_call, write_result
from hindsight.config import HerConfig, ReplayConfig
from hindsight.envs import horizon_of, make_env
from hindsight.goal_functions import EnvReward
from hindsight.replay import EpisodeStorage, HerSampler
from hindsight.replay.draw import draw_for
from hindsight.replay.relabel import HindsightGoals
from hindsight.replay.rewards import step_reward
from hindsight.replay.target import target_for
from hindsight.replay.vector_reward import per_dimension_reward
from hindsight.types import EpisodeBatch, TransitionBatch

ENV_ID = "FetchPush-v4"


def push_env() -> tuple[int, EnvReward]:
    """FetchPush's horizon (its registered time limit) and its own `compute_reward`."""
    env = make_env(ENV_ID)
    return horizon_of(env), env.unwrapped.compute_reward  # type: ignore[attr-defined]


def fill_ours(achieved: np.ndarray, desired: np.ndarray, obs: np.ndarray, actions: np.ndarray):
    episodes, horizon = actions.shape[:2]
    storage = EpisodeStorage(episodes, horizon, obs.shape[-1], achieved.shape[-1], 4)
    storage.add(
        EpisodeBatch(
            obs,
            achieved,
            desired,
            actions,
            np.zeros((episodes, horizon)),
            np.zeros((episodes, horizon), bool),
            np.full(episodes, horizon),
        )
    )
    return storage


def synthetic(episodes: int, horizon: int) -> tuple[np.ndarray, ...]:
    """FetchPush-shaped random episodes: achieved, desired goals, observations, actions."""
    rng = np.random.default_rng(0)
    achieved = rng.normal(1.0, 0.1, (episodes, horizon + 1, 3)).astype(np.float32)
    desired = np.repeat(rng.normal(1.0, 0.1, (episodes, 1, 3)), horizon, 1).astype(np.float32)
    obs = rng.normal(size=(episodes, horizon + 1, 25)).astype(np.float32)
    actions = rng.uniform(-1, 1, (episodes, horizon, 4)).astype(np.float32)
    return achieved, desired, obs, actions


def fill_sb3(achieved, desired, obs, actions, vec_env):
    from stable_baselines3 import HerReplayBuffer

    episodes, horizon = actions.shape[:2]
    size = episodes * horizon
    buffer = HerReplayBuffer(
        size,
        vec_env.observation_space,
        vec_env.action_space,
        vec_env,
        n_sampled_goal=4,
        goal_selection_strategy="future",
    )
    flat = {"observation": obs, "achieved_goal": achieved}
    for key, data in flat.items():
        buffer.observations[key][:, 0] = data[:, :-1].reshape(size, -1)
        buffer.next_observations[key][:, 0] = data[:, 1:].reshape(size, -1)
    buffer.observations["desired_goal"][:, 0] = desired.reshape(size, -1)
    buffer.next_observations["desired_goal"][:, 0] = desired.reshape(size, -1)
    buffer.actions[:, 0] = actions.reshape(size, -1)
    starts = np.repeat(np.arange(episodes) * horizon, horizon)
    buffer.ep_start[:, 0] = starts
    buffer.ep_length[:, 0] = horizon
    buffer.full, buffer.pos = True, 0
    return buffer


OPTIONS: dict[str, ReplayConfig] = {
    "n_step_3": ReplayConfig(n_step=3),
    "floating_3": ReplayConfig(n_step=3, n_step_mode="floating"),
    "lambda_3": ReplayConfig(n_step=3, n_step_mode="lambda"),
    "per_dimension": ReplayConfig(reward_mode="per_dimension"),
    "prioritized": ReplayConfig(prioritized=True),
    "fresh_0.25": ReplayConfig(fresh_frac=0.25),
}


def her_sampler(compute_reward: EnvReward, replay: ReplayConfig | None = None) -> HerSampler:
    """future goals with k = 4 and gamma 0.98, the other parts as `replay` chooses them."""
    replay = replay or ReplayConfig()
    vector = per_dimension_reward(0.05) if replay.reward_mode == "per_dimension" else None
    draw, prioritised, _ = draw_for(replay)
    return HerSampler(
        goals=HindsightGoals.from_config(HerConfig(replay_k=4)),
        target=target_for(replay, step_reward(compute_reward, vector=vector), 0.98),
        draw=draw,
        prioritised=prioritised,
    )


def option_costs(storage: EpisodeStorage, compute_reward, calls: int) -> None:
    """Microseconds per minibatch of each replay option against the plain sampler."""
    rng = np.random.default_rng(1)
    plain = her_sampler(compute_reward)
    samplers = {"plain": plain}
    for name, replay in OPTIONS.items():
        sampler = her_sampler(compute_reward, replay)
        sampler.added(storage, np.arange(storage.size))
        samplers[name] = sampler

    def step(sampler: HerSampler, size: int) -> None:
        batch = sampler.sample(storage, size, rng)
        if batch.transition is not None:  # what the trainer does after each update
            sampler.update_priorities(batch, rng.random(size))

    figures: dict[str, float | int | str] = {"env": ENV_ID, "transitions": storage.num_transitions}
    for size in (256, 2048):
        n = calls if size == 256 else max(calls // 4, 10)
        best = dict.fromkeys(samplers, float("inf"))
        for _ in range(5):
            for name, sampler in samplers.items():
                best[name] = min(best[name], time_per_call(partial(step, sampler, size), n, 1))
        for name, seconds in best.items():
            figures[f"{name}_us_{size}"] = round(seconds * 1e6, 1)
            figures[f"{name}_ratio_{size}"] = round(seconds / best["plain"], 2)
            print(
                f"batch {size:5d} {name:14s} {seconds * 1e6:8.1f} us  "
                f"{seconds / best['plain']:.2f}x plain",
                flush=True,
            )
    write_result("sampler_options", figures)


def as_tensors(batch: TransitionBatch) -> list[torch.Tensor]:
    """Every array of the batch as a tensor, as a learner's encoder takes them; the optional
    fields a plain sampler leaves None (weight, history, sequence, ...) stay out."""
    return [torch.as_tensor(v) for v in vars(batch).values() if isinstance(v, np.ndarray)]


def sampled_tensors(
    sampler: HerSampler, storage: EpisodeStorage, size: int, rng: np.random.Generator
) -> list[torch.Tensor]:
    """One minibatch, sampled and made tensors: what our side of the SB3 comparison times."""
    return as_tensors(sampler.sample(storage, size, rng))


def compare_with_sb3(transitions: int, calls: int) -> dict[str, float | int | str]:
    """Microseconds per minibatch of 256 and 2048, ours (numpy, and with tensors) and SB3's
    HerReplayBuffer.sample, on the same FetchPush-shaped random episodes."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    horizon, compute_reward = push_env()
    episodes = max(transitions // horizon, 1)
    rng = np.random.default_rng(0)
    achieved, desired, obs, actions = synthetic(episodes, horizon)

    ours = fill_ours(achieved, desired, obs, actions)
    sampler = her_sampler(compute_reward)
    sb3 = fill_sb3(achieved, desired, obs, actions, DummyVecEnv([lambda: make_env(ENV_ID)]))

    figures: dict[str, float | int | str] = {"env": ENV_ID, "transitions": episodes * horizon}
    for size in (256, 2048):
        n = calls if size == 256 else max(calls // 4, 10)
        # Interleaved rounds, best of each: both sides see the same background load.
        numpy_s = ours_s = sb3_s = float("inf")
        for _ in range(5):
            numpy_s = min(numpy_s, time_per_call(partial(sampler.sample, ours, size, rng), n, 1))
            ours_s = min(
                ours_s, time_per_call(partial(sampled_tensors, sampler, ours, size, rng), n, 1)
            )
            sb3_s = min(sb3_s, time_per_call(partial(sb3.sample, size), max(n // 4, 10), 1))
        figures[f"ours_numpy_us_{size}"] = round(numpy_s * 1e6, 1)
        figures[f"ours_us_{size}"] = round(ours_s * 1e6, 1)
        figures[f"sb3_us_{size}"] = round(sb3_s * 1e6, 1)
        figures[f"speedup_{size}"] = round(sb3_s / ours_s, 2)
        print(
            f"batch {size:5d}: ours {ours_s * 1e6:8.1f} us (numpy only {numpy_s * 1e6:.1f}), "
            f"SB3 {sb3_s * 1e6:8.1f} us, speedup {sb3_s / ours_s:.1f}x",
            flush=True,
        )
    return figures


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--transitions", type=int, default=1_000_000)
    parser.add_argument("--calls", type=int, default=200)
    parser.add_argument("--options", action="store_true", help="time the replay options")
    args = parser.parse_args()
    torch.set_num_threads(1)
    if args.options:
        horizon, compute_reward = push_env()
        data = synthetic(args.transitions // horizon, horizon)
        option_costs(fill_ours(*data), compute_reward, args.calls)
        return
    write_result("sampler", compare_with_sb3(args.transitions, args.calls))


if __name__ == "__main__":
    main()

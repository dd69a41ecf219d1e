"""Build every part of a run from its config and seed it: the one place where seeding happens.

The trainer receives these parts built; tests and tools can build their own (a different
sampler, a learner on another device) and hand them over the same way.
"""

from __future__ import annotations

import contextlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from hindsight.algos.factory import (
    RunLearner,
    build_exploration,
    build_learner,
    ppo_value_bounds,
    random_rows,
    resolve_gamma,
    target_bounds,
)
from hindsight.config import TrainConfig
from hindsight.config.checks import ConfigError, check_horizon
from hindsight.config.learners import algo_section, check_capabilities, ppo_section
from hindsight.device import check_device
from hindsight.envs import FlatGoalEnv, make_vector_env
from hindsight.envs.checks import describe_env
from hindsight.envs.grasp_start import GraspStart
from hindsight.envs.setup import open_goal_env
from hindsight.goal_functions import EnvReward, on_flat_goals
from hindsight.replay import EpisodeStorage, HerSampler
from hindsight.replay.draw import draw_for
from hindsight.replay.relabel import HindsightGoals
from hindsight.replay.residual import StepResidual
from hindsight.replay.rewards import (
    SampleReward,
    StepReward,
    build_sample_reward,
    step_reward,
    trained_reward_range,
)
from hindsight.replay.stack import ObservationStack
from hindsight.replay.storage import storage_bytes
from hindsight.replay.target import target_for
from hindsight.replay.termination import TerminationRule, rule_for_env
from hindsight.replay.vector_reward import build_vector_reward
from hindsight.seeding import derive_seed
from hindsight.training.defaults import resolve_defaults, schedule_line, step_accounting
from hindsight.types import Exploration, GoalEnvInfo, LocalReducer, Reducer


def eval_env_count(num_envs: int, episodes: int) -> int:
    """Eval envs for `episodes` in as few rounds as `num_envs` allow, with as few envs as those
    rounds need: 10 episodes on 8 envs run as 2 rounds of 5, not 2 of 8 with 6 thrown away."""
    rounds = -(-max(episodes, 1) // max(num_envs, 1))
    return -(-max(episodes, 1) // rounds)


@dataclass
class Parts:
    """Everything a run trains with; the trainer only schedules calls between them."""

    env_info: GoalEnvInfo
    envs: gym.vector.VectorEnv
    eval_envs: gym.vector.VectorEnv
    storage: EpisodeStorage
    sampler: HerSampler
    sample_reward: SampleReward | None
    """Shaped reward or count bonus used by the sampler; None keeps the env's own reward."""
    termination: TerminationRule
    """How the sampler decides `terminated` for a goal; learns from rollouts in detect mode."""
    residual: StepResidual
    """The reward check on collected episodes, and what of the env's step reward that
    compute_reward leaves out the sampler puts back (`reward.residual`)."""
    goal_env: FlatGoalEnv
    """The run's goal env: its compute_reward on flat goals is what the on-policy learners
    call; replay calls the env's own functions through `goal_functions.on_flat_goals`."""
    learner: RunLearner
    """What is evaluated and saved (`algos.factory.replay_learner` and `rollout_learner`
    give the learner of each kind in it)."""
    exploration: Exploration
    reducer: Reducer
    rng: np.random.Generator
    """Sampling, exploration and evaluation draws of this rank."""
    config: TrainConfig
    """The run's config with the env-dependent defaults decided (`hindsight.training.defaults`)."""
    defaults_note: str = ""
    """What those defaults decided and why (the start-up line), or empty."""

    def close(self) -> None:
        """Close the run's envs while their modules are loaded: some simulators (pybullet)
        print a traceback from a finaliser when their envs are left to interpreter exit. An
        env that fails to close is passed over: the run's own result or error is what counts."""
        for env in (self.envs, self.eval_envs, self.goal_env):
            with contextlib.suppress(Exception):  # e.g. a simulator already lost in a crash
                env.close()


def build_parts(config: TrainConfig, reducer: Reducer | None = None) -> Parts:
    check_device(config.device)  # before any env is built
    reducer = reducer or LocalReducer()
    torch.set_num_threads(config.torch_threads)
    torch.manual_seed(derive_seed(config.seed, reducer.rank, "torch"))
    rng = np.random.default_rng(derive_seed(config.seed, reducer.rank, "sampling"))
    # Start-up checks; goal_env brings replay's flat goals into the env's own format.
    env_info, goal_env = open_goal_env(config)
    env_info = trained_reward_range(config.reward, env_info)  # shaped or with a bonus
    config, defaults_note = resolve_defaults(config, env_info)
    check_capabilities(config)  # once algo auto is decided; before any network is built
    check_horizon(config.buffer_size, env_info.horizon)  # a buffer of at least one episode
    check_memory(config, env_info)  # before the buffer is allocated
    if config.grasp_start > 0:
        GraspStart.check(goal_env.unwrapped)  # before the vector envs are built
    termination = rule_for_env(goal_env, env_info)

    def vector(num_envs: int, grasp_start: float = 0.0) -> gym.vector.VectorEnv:
        return make_vector_env(
            config.env_id,
            num_envs,
            config.env_kwargs,
            config.vector_mode,
            config.single_goal,
            env_info,
            grasp_start,
        )

    T = env_info.horizon
    env_reward = on_flat_goals(goal_env, goal_env.env_reward)  # on replay's goals
    sample_reward = build_sample_reward(config.reward, env_reward)
    residual = build_residual(config, env_reward, env_info)
    vector_reward, reward_dim = build_vector_reward(config.replay, env_info.goal_dim)
    learner = build_learner(config, env_info, reducer.average_gradients, reward_dim)
    if reducer.world_size > 1:
        # Ranks are seeded apart, so their fresh networks differ: start from rank 0's.
        learner.load_state_dict(reducer.broadcast_state(learner.state_dict()))
    return Parts(
        env_info=env_info,
        envs=vector(config.num_envs, config.grasp_start),  # evaluation starts unaided
        eval_envs=vector(eval_env_count(config.num_envs, config.eval_episodes)),
        storage=EpisodeStorage(
            max(config.buffer_size // T, config.num_envs),
            T,
            env_info.obs_dim,
            env_info.goal_dim,
            env_info.action_dim,
        ),
        sampler=build_sampler(
            config,
            step_reward(env_reward, sample_reward, vector_reward),
            termination,
            resolve_gamma(config, T),
            planned_updates(config, T, reducer.world_size),
            sample_reward,
            residual,
        ),
        sample_reward=sample_reward,
        termination=termination,
        residual=residual,
        goal_env=goal_env,
        learner=learner,
        exploration=build_exploration(config, env_info, random_rows(config, reducer.world_size)),
        reducer=reducer,
        rng=rng,
        config=config,
        defaults_note=defaults_note,
    )


def build_sampler(
    config: TrainConfig,
    reward: StepReward,
    termination: TerminationRule,
    gamma: float,
    updates: int,
    sample_reward: SampleReward | None = None,
    residual: StepResidual | None = None,
) -> HerSampler:
    """The sampler's three parts from the run's config: what to draw, which goal, what the
    target is made of. `updates` is the run's planned length (prioritised beta annealing).
    Storage adds reach the parts that learn from them: the draw's, a termination rule that
    is still detecting, the count bonus of `sample_reward` and the reward check of
    `residual`, which the target also applies unless it is none."""
    fresh_episodes = config.replay.fresh_episodes or config.num_envs * config.episodes_per_cycle
    draw, prioritised, movement = draw_for(
        config.replay, sequence_shape(config), fresh_episodes, updates
    )
    return HerSampler(
        draw=draw,
        goals=HindsightGoals.from_config(config.her),
        target=target_for(config.replay, reward, gamma, termination, applied(residual)),
        stack=ObservationStack.of(config.encoder.stack),
        prioritised=prioritised,
        movement=movement,
        on_add=[
            part
            for part in (
                termination if termination.mode == "detect" else None,
                sample_reward,
                residual,
            )
            if part is not None
        ],
    )


def build_residual(config: TrainConfig, env_reward: EnvReward, info: GoalEnvInfo) -> StepResidual:
    """The run's reward check and `reward.residual`; a residual other than none or detect
    needs the env's own scalar reward (detect falls back to checking only)."""
    mode = config.reward.residual
    own = config.reward.is_env_reward and config.replay.reward_mode == "scalar"
    if mode in ("real", "all") and not own:
        raise ConfigError(
            f"reward.residual {mode} keeps the env's own step reward, which a shaped reward, a "
            "count bonus or per-dimension rewards replace; use reward.residual none with them"
        )
    return StepResidual(mode if own else "none", env_reward, info.step_rewards_differ)


def applied(residual: StepResidual | None) -> StepResidual | None:
    """The residual the target applies: None when it can never change a reward (none)."""
    return residual if residual is not None and residual.mode != "none" else None


def memory_needed(config: TrainConfig, info: GoalEnvInfo) -> tuple[int, int]:
    """Bytes of (the replay storage, one minibatch through the learner), estimated: the
    storage exactly ([episodes, T+1, obs | goal | goal | action] float32 plus flags), a
    minibatch roughly (its arrays and the activations and gradients of the networks)."""
    T = info.horizon
    episodes = max(config.buffer_size // T, config.num_envs)
    row = info.obs_dim + 2 * info.goal_dim + info.action_dim
    storage = storage_bytes(episodes, T, row)
    width = sum(algo_section(config).hidden_sizes)
    sample = 4 * (8 * (info.obs_dim + info.goal_dim + info.action_dim) + 16 * width)
    return storage, config.batch_size * sample


def check_memory(config: TrainConfig, info: GoalEnvInfo) -> None:
    """Refuse a buffer or batch that cannot fit in this machine's available memory, with
    the figures, instead of dying in an allocation."""
    try:
        meminfo = Path("/proc/meminfo").read_text().split()
        available = int(meminfo[meminfo.index("MemAvailable:") + 1]) * 1024
    except (OSError, ValueError, IndexError):
        return  # not Linux: no figure to compare with
    storage, batch = memory_needed(config, info)
    if storage + batch <= available:
        return
    gb = 1e9
    raise ConfigError(
        f"buffer_size={config.buffer_size} and batch_size={config.batch_size} need about "
        f"{(storage + batch) / gb:.1f} GB ({storage / gb:.1f} GB of replay storage, "
        f"{batch / gb:.1f} GB per minibatch) but this machine has {available / gb:.1f} GB "
        "available; lower --set buffer_size or --batch-size"
    )


def sequence_shape(config: TrainConfig) -> tuple[int, int] | None:
    """(sequence_length, burn_in) of the sampler's windows for a GRU encoder, else None."""
    enc = config.encoder
    return (enc.sequence_length, enc.burn_in) if enc.kind == "gru" else None


def startup_line(config: TrainConfig, parts: Parts) -> str:
    """What start-up decided about the env, with the learner's target clip: the TD-target
    clip of replay learners, PPO's clip of its value targets (coop: both); GCSL has none."""
    info = parts.env_info
    td_clip = _clip(target_bounds(config, info, resolve_gamma(config, info.horizon)))
    if config.algo in ("ppo", "coop"):
        ppo_clip = f"PPO value-target clip {_clip(ppo_value_bounds(config, info))}"
        clip = ppo_clip if config.algo == "ppo" else f"DDPG TD-target clip {td_clip}; {ppo_clip}"
    elif config.algo == "gcsl":
        clip = "no critic (GCSL fits relabeled actions)"
    else:
        clip = f"TD-target clip {td_clip}"
    decided = f"; defaults: {parts.defaults_note}" if parts.defaults_note else ""
    return f"env {config.env_id}: {describe_env(info)}; {clip}; {schedule_line(config)}{decided}"


def _clip(bounds: tuple[float, float] | None) -> str:
    return "off" if bounds is None else "[{:g}, {:g}]".format(*bounds)


def cycle_line(config: TrainConfig, parts: Parts) -> str:
    """What a cycle collects and what a learning step sees: the replay minibatch of replay
    learners; for PPO (alone or in coop) each round's own episodes, in epochs of minibatches."""
    world, horizon = parts.reducer.world_size, parts.env_info.horizon
    replay_batch = None if config.algo == "ppo" else config.batch_size
    line = step_accounting(world, config.num_envs, config.episodes_per_cycle, horizon, replay_batch)
    if config.algo not in ("ppo", "coop"):
        return line
    ppo = ppo_section(config)
    return (
        f"{line}; PPO learns from each cycle's episodes (no replay, no HER): {ppo.epochs} epochs "
        f"of minibatches of {ppo.minibatch_size} steps"
    )


def env_report(config: TrainConfig, parts: Parts) -> dict[str, Any]:
    """env.json beside config.json: the start-up decisions, the clip, the rule in force."""
    info = parts.env_info
    fields = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in vars(info).items()}
    return {
        **fields,
        "target_bounds": target_bounds(config, info, resolve_gamma(config, info.horizon)),
        "termination_in_force": parts.termination.active,
        "residual_in_force": parts.residual.active,
        "reward_check_collected": parts.residual.gap.describe("collected steps"),
    }


def write_env_report(out: Path, config: TrainConfig, parts: Parts) -> None:
    """OUT/env.json: what start-up (and rollouts since) decided about the env."""
    report = env_report(config, parts)
    (out / "env.json").write_text(json.dumps(report, indent=2, sort_keys=True))


def planned_updates(config: TrainConfig, horizon: int, world_size: int) -> int:
    """Updates a run of `total_steps` makes if every episode lasts the horizon (runs whose
    episodes end early make more): the clock of prioritised replay's beta annealing."""
    steps_per_cycle = config.num_envs * horizon * config.episodes_per_cycle * world_size
    if config.updates_per_cycle is None:
        return int(config.total_steps / world_size * config.updates_per_step)
    return -(-config.total_steps // steps_per_cycle) * config.updates_per_cycle

"""Build the learner and its exploration from a run's config: the one place that knows which
config section feeds which learner, and the discount rule gamma = 1 - 1/T."""

from __future__ import annotations

from hindsight.algos.common import GradientHook, no_gradient_sync, resolve_precision
from hindsight.algos.ddpg import DDPG
from hindsight.algos.dqn import DQN
from hindsight.algos.encoder import InputEncoder
from hindsight.algos.sac import SAC
from hindsight.algos.td3 import TD3
from hindsight.config import AlgoConfig, TrainConfig
from hindsight.exploration import EpsilonGreedy, GaussianExploration, PolicySampling
from hindsight.types import Exploration, GoalEnvInfo, Learner


def algo_section(config: TrainConfig) -> AlgoConfig:
    """The config section the chosen learner reads (`config.ddpg` for algo ddpg, ...)."""
    section: AlgoConfig = getattr(config, config.algo)
    return section


def resolve_gamma(config: TrainConfig, horizon: int) -> float:
    """The section's gamma, or 1 - 1/T when unset (0.98 for the Fetch tasks' T = 50)."""
    gamma = algo_section(config).gamma
    return gamma if gamma is not None else 1.0 - 1.0 / horizon


def target_bounds(
    config: TrainConfig, env_info: GoalEnvInfo, gamma: float
) -> tuple[float, float] | None:
    """Where TD targets are clipped: the range of discounted returns of rewards in the range
    start-up found, [r_min, r_max]. Episodes may end after one step or never, so
    [min(r_min, r_min/(1-gamma)), max(r_max, r_max/(1-gamma))]: for -1/0 rewards baselines'
    clip_return [-1/(1-gamma), 0], for 0/1 [0, 1/(1-gamma)]. Nowhere when clip_target is off
    or the range is unknown (a shaped reward nobody declared a range for)."""
    if not algo_section(config).clip_target or env_info.reward_range is None:
        return None
    low, high = env_info.reward_range
    horizon = 1.0 / (1.0 - gamma)
    return min(low, low * horizon), max(high, high * horizon)


def build_learner(
    config: TrainConfig,
    env_info: GoalEnvInfo,
    grad_hook: GradientHook = no_gradient_sync,
    reward_dim: int = 1,
) -> Learner:
    """`reward_dim` > 1: critics with one output per reward dimension (multi-reward)."""
    encoder = InputEncoder(env_info.obs_dim, env_info.goal_dim, config.normalizer, config.device)
    bounds = target_bounds(config, env_info, resolve_gamma(config, env_info.horizon))
    args = (env_info, encoder, bounds, grad_hook, reward_dim)
    precision = resolve_precision(config.precision, config.device)  # DQN stays fp32
    match config.algo:
        case "ddpg":
            return DDPG(config.ddpg, *args, precision=precision)
        case "td3":
            return TD3(config.td3, *args, precision=precision)
        case "sac":
            return SAC(config.sac, *args, precision=precision)
        case "dqn":
            return DQN(config.dqn, *args)
    raise ValueError(f"unknown algo {config.algo!r}")


def build_exploration(config: TrainConfig, env_info: GoalEnvInfo) -> Exploration:
    """DDPG and TD3: Gaussian noise plus random actions; SAC: its own policy's samples;
    DQN: epsilon-greedy with a linear schedule."""
    if config.algo == "dqn":
        dqn = config.dqn
        if env_info.discrete_actions is None:
            raise ValueError("DQN needs a Discrete action space; for a Box one use --algo ddpg")
        return EpsilonGreedy(
            env_info.discrete_actions, dqn.epsilon_start, dqn.epsilon_end, dqn.epsilon_decay_steps
        )
    if config.algo == "sac":
        return PolicySampling()
    section = config.td3 if config.algo == "td3" else config.ddpg
    return GaussianExploration(section.noise_eps, section.random_eps)

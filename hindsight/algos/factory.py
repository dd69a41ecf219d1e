"""Build the learner and its exploration from a run's config: the one place that knows which
config section feeds which learner, and so which gamma (`config_fields.resolve_discount`)."""

from __future__ import annotations

from hindsight.algos.common import GradientHook, no_gradient_sync, resolve_precision
from hindsight.algos.coop import Coop
from hindsight.algos.ddpg import DDPG
from hindsight.algos.dqn import DQN
from hindsight.algos.encoder import InputEncoder
from hindsight.algos.gcsl import GCSL
from hindsight.algos.noisy import NoisyMLP
from hindsight.algos.ppo import PPO
from hindsight.algos.recurrent import GRUEncoder
from hindsight.algos.sac import SAC
from hindsight.algos.stack import StackEncoder
from hindsight.algos.td3 import TD3
from hindsight.config import AlgoConfig, TrainConfig
from hindsight.config_fields import resolve_discount
from hindsight.exploration import (
    EpsilonGreedy,
    GaussianExploration,
    NoisyHeads,
    OrnsteinUhlenbeck,
    PolicySampling,
)
from hindsight.types import Exploration, GoalEnvInfo, Learner


def algo_section(config: TrainConfig) -> AlgoConfig:
    """The config section the chosen learner reads (`config.ddpg` for algo ddpg, ...; coop's
    replay learner is DDPG, so its gamma and target clip come from `config.ddpg`)."""
    if config.algo == "auto":
        raise ValueError(
            "algo auto is decided once the env is inspected (hindsight.defaults."
            "resolve_defaults, called by build_parts); resolve it first or give algo"
        )
    section: AlgoConfig = getattr(config, "ddpg" if config.algo == "coop" else config.algo)
    return section


def resolve_gamma(config: TrainConfig, horizon: int) -> float:
    """The section's gamma, or 1 - 1/T when unset (0.98 for the Fetch tasks' T = 50)."""
    return resolve_discount(algo_section(config).gamma, horizon)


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
    return return_bounds(env_info.reward_range, gamma)


def return_bounds(reward_range: tuple[float, float], gamma: float) -> tuple[float, float]:
    """[min(r_min, r_min/(1-gamma)), max(r_max, r_max/(1-gamma))]; see `target_bounds`."""
    low, high = reward_range
    horizon = 1.0 / (1.0 - gamma)
    return min(low, low * horizon), max(high, high * horizon)


def build_encoder(config: TrainConfig, env_info: GoalEnvInfo) -> InputEncoder:
    """The plain encoder, the stacking one for encoder.stack > 1, the GRU for kind gru."""
    dims = (env_info.obs_dim, env_info.goal_dim)
    if config.encoder.kind == "gru":
        hidden = config.encoder.gru_hidden
        return GRUEncoder(*dims, hidden, config.normalizer, config.device)
    if config.encoder.stack > 1:
        return StackEncoder(*dims, config.encoder.stack, config.normalizer, config.device)
    return InputEncoder(*dims, config.normalizer, config.device)


def build_learner(
    config: TrainConfig,
    env_info: GoalEnvInfo,
    grad_hook: GradientHook = no_gradient_sync,
    reward_dim: int = 1,
) -> Learner:
    """`reward_dim` > 1: critics with one output per reward dimension (multi-reward)."""
    encoder = build_encoder(config, env_info)
    bounds = target_bounds(config, env_info, resolve_gamma(config, env_info.horizon))
    args = (env_info, encoder, bounds, grad_hook, reward_dim)
    precision = resolve_precision(config.precision, config.device)  # DQN stays fp32
    match config.algo:
        case "ddpg":
            actor = noisy_actor(config, encoder, env_info)
            return DDPG(config.ddpg, *args, precision=precision, actor=actor)
        case "td3":
            return TD3(config.td3, *args, precision=precision)
        case "sac":
            return SAC(config.sac, *args, precision=precision)
        case "dqn":
            return DQN(config.dqn, *args)
        case "gcsl":
            return GCSL(config.gcsl, env_info, encoder, bounds, grad_hook)
        case "ppo":
            return build_ppo(config, env_info, encoder, grad_hook)
        case "coop":
            ddpg = DDPG(config.ddpg, *args, precision=precision)
            return Coop(config.coop, ddpg, build_ppo(config, env_info, encoder, grad_hook))
    raise ValueError(f"unknown algo {config.algo!r}")


def build_ppo(
    config: TrainConfig, env_info: GoalEnvInfo, encoder: InputEncoder, grad_hook: GradientHook
) -> PPO:
    """PPO with its own gamma (ppo.gamma, else 1 - 1/T) and its return-range clip."""
    bounds = ppo_value_bounds(config, env_info)
    return PPO(config.ppo, env_info, encoder, bounds, grad_hook, ppo_gamma(config, env_info))


def ppo_gamma(config: TrainConfig, env_info: GoalEnvInfo) -> float:
    """PPO's discount: ppo.gamma, else 1 - 1/T (its own also under coop, where DDPG's differs)."""
    return resolve_discount(config.ppo.gamma, env_info.horizon)


def ppo_value_bounds(config: TrainConfig, env_info: GoalEnvInfo) -> tuple[float, float] | None:
    """Where PPO clips its value targets (GAE returns) and bootstrap values: the return range
    of `target_bounds` at PPO's gamma; nowhere when ppo.clip_target is off or the range is
    unknown."""
    if not config.ppo.clip_target or env_info.reward_range is None:
        return None
    return return_bounds(env_info.reward_range, ppo_gamma(config, env_info))


def noisy_actor(
    config: TrainConfig, encoder: InputEncoder, env_info: GoalEnvInfo
) -> NoisyMLP | None:
    """The NoisyLinear actor of exploration.kind=noisy, one noise head per env; else None."""
    if config.exploration.kind != "noisy":
        return None
    return NoisyMLP(
        encoder.out_dim,
        config.ddpg.hidden_sizes,
        env_info.action_dim,
        heads=config.num_envs,
        sigma0=config.exploration.noisy_sigma0,
    )


def build_exploration(config: TrainConfig, env_info: GoalEnvInfo) -> Exploration:
    """DDPG and TD3: Gaussian noise plus random actions, or `exploration.kind` ou / noisy;
    SAC: its own policy's samples; DQN: epsilon-greedy with a linear schedule."""
    explore = config.exploration
    if explore.kind == "ou":
        return OrnsteinUhlenbeck(explore.ou_theta, explore.ou_sigma, explore.ou_dt)
    if explore.kind == "noisy":
        return NoisyHeads(explore.noisy_renoise)
    if config.algo == "dqn":
        dqn = config.dqn
        if env_info.discrete_actions is None:
            raise ValueError("DQN needs a Discrete action space; for a Box one use --algo ddpg")
        return EpsilonGreedy(
            env_info.discrete_actions, dqn.epsilon_start, dqn.epsilon_end, dqn.epsilon_decay_steps
        )
    if config.algo in ("sac", "ppo", "coop"):
        return PolicySampling()  # coop: PPO's samples (DDPG's own, if it acts, are Gaussian)
    if config.algo == "gcsl":
        gcsl = config.gcsl
        if env_info.discrete_actions is not None:
            return EpsilonGreedy(env_info.discrete_actions, gcsl.random_eps, gcsl.random_eps, 0)
        return GaussianExploration(gcsl.noise_eps, gcsl.random_eps)
    section = config.td3 if config.algo == "td3" else config.ddpg
    return GaussianExploration(section.noise_eps, section.random_eps)

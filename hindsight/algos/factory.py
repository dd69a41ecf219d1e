"""Build the learner and its exploration from a run's config: each algo's builder, named by
its registry entry (`hindsight.config.learners.LEARNERS`), the gamma and target clip of its
section (`config.fields.resolve_discount`), and which learner of a run is of which kind."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import replace

from hindsight.algos.common import GradientHook, no_gradient_sync, resolve_precision
from hindsight.algos.coop import Coop
from hindsight.algos.ddpg import DDPG
from hindsight.algos.dqn import DQN
from hindsight.algos.encoder import InputEncoder
from hindsight.algos.exploration import (
    EpsilonGreedy,
    GaussianExploration,
    NoisyHeads,
    OrnsteinUhlenbeck,
    PolicySampling,
    RandomStart,
)
from hindsight.algos.gcsl import GCSL
from hindsight.algos.kinds import OffPolicyLearner, OnPolicyLearner
from hindsight.algos.learner import LearnerSetup
from hindsight.algos.noisy import NoisyMLP
from hindsight.algos.ppo import PPO
from hindsight.algos.recurrent import GRUEncoder
from hindsight.algos.sac import SAC
from hindsight.algos.stack import StackEncoder
from hindsight.algos.td3 import TD3
from hindsight.config import TrainConfig
from hindsight.config.fields import resolve_discount
from hindsight.config.learners import (
    LEARNERS,
    CoopConfig,
    DDPGConfig,
    DQNConfig,
    GCSLConfig,
    SACConfig,
    TD3Config,
    algo_section,
    clips_target,
    ppo_section,
    section_of,
)
from hindsight.types import Exploration, GoalEnvInfo

RunLearner = OffPolicyLearner | OnPolicyLearner | Coop
"""What `build_learner` returns: a learner of either kind (`algos.kinds`), or coop's pair."""


def replay_learner(learner: RunLearner) -> OffPolicyLearner:
    """The learner that replay's minibatches train: the run's own, or coop's DDPG."""
    if learner.kind == "on_policy":
        raise TypeError(f"{type(learner).__name__} learns from its own rounds, not from replay")
    return learner.ddpg if learner.kind == "coop" else learner


def rollout_learner(learner: RunLearner) -> OnPolicyLearner:
    """The learner that learns from each round's own episodes: PPO, alone or in coop."""
    if learner.kind == "off_policy":
        raise TypeError(f"{type(learner).__name__} learns from replay, not from its own rounds")
    return learner.ppo if learner.kind == "coop" else learner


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
    if not clips_target(algo_section(config)) or env_info.reward_range is None:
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


Builder = Callable[[TrainConfig, LearnerSetup], "RunLearner"]
"""What a registry entry's `build` names: the learner of a run from its config and setup."""


def build_learner(
    config: TrainConfig,
    env_info: GoalEnvInfo,
    grad_hook: GradientHook = no_gradient_sync,
    reward_dim: int = 1,
) -> RunLearner:
    """The learner the registry entry of `config.algo` builds. `reward_dim` > 1: critics with
    one output per reward dimension (multi-reward)."""
    encoder = build_encoder(config, env_info)
    bounds = target_bounds(config, env_info, resolve_gamma(config, env_info.horizon))
    setup = LearnerSetup(env_info, encoder, bounds, grad_hook, reward_dim)
    return builder(config.algo)(config, setup)


def builder(algo: str) -> Builder:
    """The function `module:function` (a module of `hindsight.algos`) that builds `algo`."""
    if algo not in LEARNERS:
        raise ValueError(f"unknown algo {algo!r}")
    module, _, function = LEARNERS[algo].build.partition(":")
    built: Builder = getattr(importlib.import_module(f"hindsight.algos.{module}"), function)
    return built


def mixed(config: TrainConfig, setup: LearnerSetup) -> LearnerSetup:
    """`setup` with bf16 where the hardware has it, for the learners whose updates autocast
    (DDPG, TD3, SAC); DQN, GCSL and PPO stay fp32."""
    return replace(setup, precision=resolve_precision(config.precision, config.device))


def build_ddpg(config: TrainConfig, setup: LearnerSetup) -> DDPG:
    actor = noisy_actor(config, section_of(config, DDPGConfig), setup)
    return DDPG(section_of(config, DDPGConfig), mixed(config, setup), actor)


def build_td3(config: TrainConfig, setup: LearnerSetup) -> TD3:
    return TD3(section_of(config, TD3Config), mixed(config, setup))


def build_sac(config: TrainConfig, setup: LearnerSetup) -> SAC:
    return SAC(section_of(config, SACConfig), mixed(config, setup))


def build_dqn(config: TrainConfig, setup: LearnerSetup) -> DQN:
    return DQN(section_of(config, DQNConfig), setup)


def build_gcsl(config: TrainConfig, setup: LearnerSetup) -> GCSL:
    return GCSL(section_of(config, GCSLConfig), setup)


def build_ppo(config: TrainConfig, setup: LearnerSetup) -> PPO:
    """PPO with its own gamma (its section's, else 1 - 1/T) and its return-range clip."""
    info = setup.env_info
    bounds = ppo_value_bounds(config, info)
    return PPO(ppo_section(config), replace(setup, target_bounds=bounds), ppo_gamma(config, info))


def build_coop(config: TrainConfig, setup: LearnerSetup) -> Coop:
    coop = section_of(config, CoopConfig)
    return Coop(coop, DDPG(coop.ddpg, mixed(config, setup)), build_ppo(config, setup))


def ppo_gamma(config: TrainConfig, env_info: GoalEnvInfo) -> float:
    """PPO's discount: its section's gamma, else 1 - 1/T (its own under coop too)."""
    return resolve_discount(ppo_section(config).gamma, env_info.horizon)


def ppo_value_bounds(config: TrainConfig, env_info: GoalEnvInfo) -> tuple[float, float] | None:
    """Where PPO clips its value targets (GAE returns) and bootstrap values: the return range
    of `target_bounds` at PPO's gamma; nowhere when its clip_target is off or the range is
    unknown."""
    if not ppo_section(config).clip_target or env_info.reward_range is None:
        return None
    return return_bounds(env_info.reward_range, ppo_gamma(config, env_info))


def noisy_actor(config: TrainConfig, ddpg: DDPGConfig, setup: LearnerSetup) -> NoisyMLP | None:
    """The NoisyLinear actor of exploration.kind=noisy, one noise head per env; else None."""
    if config.exploration.kind != "noisy":
        return None
    return NoisyMLP(
        setup.encoder.out_dim,
        ddpg.hidden_sizes,
        setup.env_info.action_dim,
        heads=config.num_envs,
        sigma0=config.exploration.noisy_sigma0,
    )


def build_exploration(
    config: TrainConfig, env_info: GoalEnvInfo, random_rows: int | None = None
) -> Exploration:
    """The learner's exploration, behind uniform random first steps where
    exploration.random_steps asks for them: `random_rows` of this process's env steps (default:
    all of them, one process; a resumed actor process passes what is left)."""
    own = learner_exploration(config, env_info)
    rows = config.exploration.random_steps if random_rows is None else random_rows
    if rows <= 0:
        return own
    return RandomStart(own, rows, env_info.action_dim, env_info.discrete_actions)


def random_rows(config: TrainConfig, world_size: int, env_steps: int = 0) -> int:
    """This process's share of the random first steps still to come, `env_steps` (all ranks)
    into the run: exploration.random_steps is counted like total_steps, over every rank."""
    left = max(0, config.exploration.random_steps - env_steps)
    return -(-left // world_size)


def learner_exploration(config: TrainConfig, env_info: GoalEnvInfo) -> Exploration:
    """exploration.kind ou or noisy (the config's checks refuse them to a learner that does not
    declare NOISE_PROCESS or NOISY_ACTOR); else each learner's own: Gaussian noise plus random
    actions (DDPG, TD3 and GCSL's Box actions, each with its section's noise_eps and
    random_eps), epsilon-greedy (DQN with a linear schedule, GCSL's Discrete actions at
    random_eps), or sampling its own policy (SAC, PPO, and coop, where PPO collects)."""
    explore, algo = config.exploration, config.algo
    if explore.kind == "ou":
        return OrnsteinUhlenbeck(explore.ou_theta, explore.ou_sigma, explore.ou_dt)
    if explore.kind == "noisy":
        return NoisyHeads(explore.noisy_renoise)
    section = config.learner
    match section:
        case DDPGConfig() | TD3Config():
            return GaussianExploration(section.noise_eps, section.random_eps)
        case DQNConfig():
            return epsilon_greedy(section, env_info)
        case GCSLConfig():
            if env_info.discrete_actions is not None:
                eps = section.random_eps
                return EpsilonGreedy(env_info.discrete_actions, eps, eps, 0)
            return GaussianExploration(section.noise_eps, section.random_eps)
        case None:
            raise ValueError(f"algo {algo} has no learner yet: resolve algo auto first")
    # SAC, PPO, coop (PPO's samples; DDPG's own, if it acts, are Gaussian), and any learner
    # that samples its own policy.
    return PolicySampling()


def epsilon_greedy(dqn: DQNConfig, env_info: GoalEnvInfo) -> EpsilonGreedy:
    """DQN's epsilon-greedy, epsilon falling linearly from epsilon_start to epsilon_end."""
    if env_info.discrete_actions is None:
        raise ValueError("DQN needs a Discrete action space; for a Box one use --algo ddpg")
    return EpsilonGreedy(
        env_info.discrete_actions, dqn.epsilon_start, dqn.epsilon_end, dqn.epsilon_decay_steps
    )

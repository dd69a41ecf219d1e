"""The learners a run can choose (`algo`), each with its config section and capabilities.

`LEARNERS` is the one registry: for each algo, the dataclass of its `[learner]` section, what
it can be asked for (`Capability`) and the function that builds it
(`module:function`, imported when a run is built, so the config imports no learner). A run
carries the section of its own learner only. This module imports nothing of the package but
`hindsight.config.checks` and `hindsight.config.fields`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import TYPE_CHECKING, Annotated, Literal, TypeVar

from hindsight.config import checks
from hindsight.config.fields import (
    AT_LEAST_ONE,
    NON_NEGATIVE,
    POSITIVE,
    PROBABILITY,
    TAU,
    Discount,
    Gamma,
    Pair,
    Range,
    Widths,
)

if TYPE_CHECKING:
    from hindsight.config import TrainConfig

SECTION = "learner"
"""The name of the learner's section in a config (`learner.tau`, `[learner]`)."""


class Capability(Enum):
    """What a config can ask of a learner. The value completes "needs a learner that ..."."""

    TD_ERRORS = "reports per-sample TD errors"
    """replay.prioritized: priorities are set from each update's |TD errors|."""
    SEQUENCE_INPUT = "trains a recurrent encoder through its critic"
    """encoder.kind=gru: the GRU learns from the critic's loss on sequence windows."""
    STACKED_INPUT = "reads stacked observations in its updates"
    """encoder.stack > 1: updates encode the sampler's stacks of past observations."""
    NOISE_PROCESS = "adds the chosen noise to a deterministic actor"
    """exploration.kind=ou: Ornstein-Uhlenbeck noise on a deterministic actor's actions."""
    NOISY_ACTOR = "has an actor of noisy layers"
    """exploration.kind=noisy: a NoisyLinear actor with one noise head per env."""
    OFF_POLICY = "learns from actions it did not choose"
    """exploration.random_steps: the first steps act uniformly at random."""


TD_LEARNER = frozenset({Capability.TD_ERRORS, Capability.STACKED_INPUT, Capability.OFF_POLICY})
"""What every TD learner here has (DQN, SAC): per-sample TD errors, updates that read the
encoder's batches, stacked ones too, and learning from actions of any source."""
ACTOR_CRITIC = TD_LEARNER | {Capability.SEQUENCE_INPUT, Capability.NOISE_PROCESS}
"""DDPG's and TD3's besides: a critic whose loss trains a GRU encoder, and a deterministic
actor that explores with the noise the config chooses."""


@dataclass(frozen=True)
class DDPGConfig:
    hidden_sizes: Annotated[tuple[int, ...], Widths()] = (256, 256, 256)
    """Hidden layer widths of actor and critic (ReLU)."""
    actor_lr: Annotated[float, POSITIVE] = 1e-3
    """Adam learning rate of the actor."""
    critic_lr: Annotated[float, POSITIVE] = 1e-3
    """Adam learning rate of the critic(s)."""
    gamma: Annotated[float | None, Discount(example_horizon=50)] = None
    tau: Annotated[float, TAU] = 0.05
    """Target update rate: targets move this fraction toward the online nets at each target
    update (once per cycle; baselines' polyak 0.95 is tau 0.05)."""
    action_l2: Annotated[float, NON_NEGATIVE] = 1.0
    """L2 penalty on the actor's pre-scaled (tanh) output."""
    clip_target: bool = True
    """Clip the critic target to the discounted-return range of the reward range found at
    start-up ([-1/(1-gamma), 0] for -1/0 rewards); no clip where that range is unknown."""
    random_eps: Annotated[float, PROBABILITY] = 0.3
    """Exploration: probability of a uniform random action."""
    noise_eps: Annotated[float, NON_NEGATIVE] = 0.2
    """Exploration: std of Gaussian action noise, as a fraction of the action range."""
    layer_norm: bool = False
    """LayerNorm after each hidden Linear of actor and critic (mrl's Fetch nets)."""
    critics: Annotated[int, Range(ge=1, note="1: the one critic of DDPG")] = 1
    """Critics in an ensemble of one shape (REDQ, Chen et al. 2021), run as one batched
    network: each regresses on the same TD target and the actor climbs their mean Q. 1: the
    one critic of DDPG."""
    critic_subset: Annotated[int, AT_LEAST_ONE] = 2
    """With critics > 1: the TD target takes the min over this many target critics, drawn
    at random without replacement for each update (REDQ's M; 2 as in the paper; equal to
    critics: the min over all). At most critics; unused with one critic."""

    def __post_init__(self) -> None:
        checks.check_fields(self, SECTION)
        checks.check_discount_clip(SECTION, self.gamma, self.clip_target)
        checks.check_critic_subset(SECTION, self.critics, self.critic_subset)


@dataclass(frozen=True)
class DQNConfig:
    hidden_sizes: Annotated[tuple[int, ...], Widths()] = (256,)
    """Hidden layer widths of Q(o || g, .) (ReLU); the paper's bit-flipping net is one of 256."""
    lr: Annotated[float, POSITIVE] = 1e-3
    """Adam learning rate of the Q network."""
    gamma: Gamma = None
    tau: Annotated[float, Range(gt=0, le=1, note="1 copies the online net")] = 1.0
    """Target update rate per target update (once per cycle); 1 copies the online net, DQN's
    periodic target. 0.05 learnt bit flipping n=50 far slower."""
    double: bool = True
    """Double DQN: the online net picks the next action and the target net values it."""
    loss: Literal["mse", "huber"] = "mse"
    """TD loss: mse or huber (smooth L1, delta 1). Huber caps the gradient of the large early
    errors of -1/0 returns and was slower on bit flipping; it suits unbounded rewards."""
    clip_target: bool = True
    """Clip the TD target to the discounted-return range of the reward range found at
    start-up ([-1/(1-gamma), 0] for -1/0 rewards); no clip where that range is unknown."""
    epsilon_start: Annotated[float, PROBABILITY] = 1.0
    """Epsilon-greedy: probability of a uniform random action at the first step."""
    epsilon_end: Annotated[float, PROBABILITY] = 0.1
    """Epsilon after the decay; kept from then on."""
    epsilon_decay_steps: Annotated[int, NON_NEGATIVE] = 10_000
    """Exploring env steps (per process) over which epsilon falls linearly; 0: always end."""

    def __post_init__(self) -> None:
        checks.check_fields(self, SECTION)
        checks.check_discount_clip(SECTION, self.gamma, self.clip_target)


@dataclass(frozen=True)
class TD3Config:
    hidden_sizes: Annotated[tuple[int, ...], Widths()] = (256, 256, 256)
    """Hidden layer widths of the actor and of each of the twin critics (ReLU)."""
    actor_lr: Annotated[float, POSITIVE] = 1e-3
    """Adam learning rate of the actor."""
    critic_lr: Annotated[float, POSITIVE] = 1e-3
    """Adam learning rate of the critic(s)."""
    gamma: Gamma = None
    tau: Annotated[float, TAU] = 0.005
    """Soft target update fraction, applied at every delayed actor step (not per cycle)."""
    policy_delay: Annotated[int, AT_LEAST_ONE] = 2
    """Critic steps per actor (and target) step."""
    target_noise: Annotated[float, NON_NEGATIVE] = 0.2
    """Std of the smoothing noise on target actions, in [-1, 1] action units."""
    target_noise_clip: Annotated[float, NON_NEGATIVE] = 0.5
    """Smoothing noise is clipped to +-this."""
    action_l2: Annotated[float, NON_NEGATIVE] = 1.0
    """L2 penalty on the actor's pre-scaled (tanh) output."""
    clip_target: bool = True
    """Clip the critic target to the discounted-return range of the reward range found at
    start-up ([-1/(1-gamma), 0] for -1/0 rewards); no clip where that range is unknown."""
    random_eps: Annotated[float, PROBABILITY] = 0.3
    """Exploration: probability of a uniform random action."""
    noise_eps: Annotated[float, NON_NEGATIVE] = 0.2
    """Exploration: std of Gaussian action noise, as a fraction of the action range."""

    def __post_init__(self) -> None:
        checks.check_fields(self, SECTION)
        checks.check_discount_clip(SECTION, self.gamma, self.clip_target)


@dataclass(frozen=True)
class SACConfig:
    hidden_sizes: Annotated[tuple[int, ...], Widths()] = (128, 128, 128)
    """Hidden layer widths of the actor and of each of the twin critics (ReLU). 3x128 trains
    about 2.7x the env steps per second of 3x256 on a CPU and learned the goal-env suite
    no worse; write [256,256,256] for the nets of openai-baselines."""
    actor_lr: Annotated[float, POSITIVE] = 1e-3
    """Adam learning rate of the actor."""
    critic_lr: Annotated[float, POSITIVE] = 1e-3
    """Adam learning rate of the critic(s)."""
    alpha_lr: Annotated[float, POSITIVE] = 1e-3
    """Learning rate of log(alpha), the entropy temperature."""
    gamma: Gamma = None
    tau: Annotated[float, TAU] = 0.005
    """Soft target update fraction, applied after every critic step (not per cycle)."""
    init_alpha: Annotated[float, POSITIVE] = 0.1
    """Initial entropy temperature."""
    target_entropy: Annotated[float | None, Range(none="-action_dim")] = None
    """Entropy the temperature aims for; None resolves to -action_dim."""
    log_std_bounds: Annotated[tuple[float, ...], Pair(strict=True, example="[-20,2]")] = (
        -20.0,
        2.0,
    )
    """Clamp of the actor's log standard deviation (low, high)."""
    action_l2: Annotated[float, NON_NEGATIVE] = 0.0
    """L2 penalty on the squashed (pre-scaled) action; 0 by default as entropy already
    regularises the policy."""
    clip_target: bool = True
    """Clip the soft target to the discounted-return range of the reward range found at
    start-up ([-1/(1-gamma), 0] for -1/0 rewards); no clip where that range is unknown."""

    def __post_init__(self) -> None:
        checks.check_fields(self, SECTION)
        checks.check_discount_clip(SECTION, self.gamma, self.clip_target)


@dataclass(frozen=True)
class PPOConfig:
    """PPO (Schulman et al. 2017) for Box actions, on-policy: a PPO round is one cycle, whose
    num_envs * episodes_per_cycle fresh episodes are the rollout (no replay, no HER; the
    reward is the env's compute_reward for the episode's own goal). The policy is
    tanh(x), x ~ N(mean(o || g), exp(log_std)); acting deterministically takes tanh(mean)."""

    hidden_sizes: Annotated[tuple[int, ...], Widths()] = (256, 256, 256)
    """Hidden layer widths of the policy mean and of the value function (ReLU); coop needs the
    mean's to equal learner.ddpg.hidden_sizes, as the actors are copied into each other."""
    lr: Annotated[float, POSITIVE] = 3e-4
    """Adam learning rate of policy, log std and value function (one optimiser)."""
    gamma: Gamma = None
    gae_lambda: Annotated[
        float, Range(ge=0, le=1, note="0: one-step TD advantage, 1: Monte Carlo")
    ] = 0.95
    """lambda of GAE (Schulman et al. 2016): 0 is the one-step TD advantage, 1 Monte Carlo."""
    clip_range: Annotated[float, Range(gt=0, lt=1, note="PPO's epsilon, 0.2 in the paper")] = 0.2
    """epsilon of the clipped surrogate: the ratio pi/pi_old is clipped to [1 - eps, 1 + eps]."""
    epochs: Annotated[int, AT_LEAST_ONE] = 10
    """Passes over each rollout."""
    minibatch_size: Annotated[int, AT_LEAST_ONE] = 64
    """Steps per gradient step; each epoch shuffles the rollout into minibatches of this size
    (the last one smaller)."""
    ent_coef: Annotated[float, Range(ge=0, note="0: no entropy bonus")] = 0.0
    """Entropy bonus weight (entropy of the Gaussian before tanh); 0: none (CleanRL and SB3's
    default for continuous actions)."""
    vf_coef: Annotated[float, POSITIVE] = 0.5
    """Weight of the value loss in the joint loss."""
    max_grad_norm: Annotated[float, POSITIVE] = 0.5
    """Global gradient-norm clip of each step."""
    init_log_std: Annotated[float, Range(ge=-5, le=2)] = 0.0
    """Initial log std of the Gaussian (state-independent, learnt)."""
    normalize_advantage: bool = True
    """Standardise the advantages of each minibatch (mean 0, std 1)."""
    clip_target: bool = True
    """Clip the value targets (GAE returns) and bootstrap values to the discounted-return
    range of the reward range found at start-up; no clip where that range is unknown."""

    def __post_init__(self) -> None:
        checks.check_fields(self, SECTION)
        checks.check_discount_clip(SECTION, self.gamma, self.clip_target)


@dataclass(frozen=True)
class CoopConfig:
    """PPO+DDPG cooperation (`--algo coop`). PPO's sampled episodes feed its own on-policy
    update and DDPG+HER's replay; DDPG, the learner that is evaluated and checkpointed as the
    run's policy, learns only from them (unless ddpg_act_every). A round is one cycle: sync,
    collect, DDPG updates, PPO update, sync. learner.ddpg.* configures DDPG, learner.ppo.*
    PPO; the two share one input normaliser."""

    mode: Literal["v1", "v2"] = "v1"
    """v1: copy the actors one way at a time (PPO's mean <- DDPG's actor before rounds,
    DDPG's online actor <- PPO's mean after rounds; targets adapt by their soft updates).
    v2: after every swap_every-th round exchange the actors outright (DDPG's online and
    target actor take PPO's mean, PPO's mean takes DDPG's online actor; Adam moments move
    with the weights)."""
    ppo_from_ddpg_every: Annotated[int, Range(ge=0, unit="rounds", note="0: never")] = 1
    """v1: before every N-th round PPO's policy mean becomes a copy of DDPG's actor (1: every
    round, a round being each env's episode). 0: never."""
    ddpg_from_ppo_every: Annotated[int, Range(ge=0, unit="rounds", note="0: never")] = 2
    """v1: after every N-th round DDPG's online actor becomes a copy of PPO's mean. 0: never."""
    swap_every: Annotated[int, Range(ge=1, unit="rounds")] = 2
    """v2: after every N-th round the actors swap."""
    ddpg_act_every: Annotated[int, Range(ge=0, unit="rounds", note="0: DDPG never acts")] = 0
    """Every N-th round DDPG also collects one batch of episodes with its own exploration
    (learner.ddpg.noise_eps, random_eps) into the replay only (PPO never sees them); 0: DDPG
    never acts."""
    ddpg: DDPGConfig = field(default_factory=DDPGConfig)
    """The replay learner: DDPG's section."""
    ppo: PPOConfig = field(default_factory=PPOConfig)
    """The explorer: PPO's section."""

    def __post_init__(self) -> None:
        checks.check_fields(self, SECTION)
        checks.check_coop_mode(self.mode, checks.changed_fields(self))


@dataclass(frozen=True)
class GCSLConfig:
    """Goal-conditioned supervised learning (Ghosh et al. 2021): (s_t, a_t) relabeled with a
    goal achieved later in the same episode (the sampler's `future` goals), the policy fit by
    maximum likelihood; no critic, no reward."""

    hidden_sizes: Annotated[tuple[int, ...], Widths()] = (256, 256)
    """Hidden layer widths of the policy (ReLU)."""
    lr: Annotated[float, POSITIVE] = 1e-3
    """Adam learning rate of the policy."""
    gamma: Gamma = None
    """Only the discount the sampler attaches to samples; GCSL's loss has none."""
    random_eps: Annotated[float, PROBABILITY] = 0.3
    """Exploration: probability of a uniform random action (discrete and Box actions)."""
    noise_eps: Annotated[float, NON_NEGATIVE] = 0.2
    """Exploration (Box actions): std of Gaussian action noise, in [-1, 1] units."""

    def __post_init__(self) -> None:
        checks.check_fields(self, SECTION)


@dataclass(frozen=True)
class LearnerSpec:
    """One learner of the registry: its section's dataclass, what it can be asked for, and
    the `module:function` that builds it from a run's config (`hindsight.algos.factory`)."""

    config: type
    capabilities: frozenset[Capability]
    build: str


LEARNERS: dict[str, LearnerSpec] = {
    "ddpg": LearnerSpec(DDPGConfig, ACTOR_CRITIC | {Capability.NOISY_ACTOR}, "factory:build_ddpg"),
    "td3": LearnerSpec(TD3Config, ACTOR_CRITIC, "factory:build_td3"),
    "sac": LearnerSpec(SACConfig, TD_LEARNER, "factory:build_sac"),
    "dqn": LearnerSpec(DQNConfig, TD_LEARNER, "factory:build_dqn"),
    "gcsl": LearnerSpec(
        GCSLConfig,
        frozenset({Capability.STACKED_INPUT, Capability.OFF_POLICY}),
        "factory:build_gcsl",
    ),
    "ppo": LearnerSpec(PPOConfig, frozenset(), "factory:build_ppo"),
    "coop": LearnerSpec(CoopConfig, frozenset(), "factory:build_coop"),
}
"""algo -> its learner, in the order refusals name them. GCSL is supervised (no TD target,
no critic); PPO learns on-policy from plain observations; coop's DDPG updates go through
the pair, which reports no TD errors. `build` names a function of `hindsight.algos`."""

CAPABILITIES: dict[str, frozenset[Capability]] = {a: s.capabilities for a, s in LEARNERS.items()}
"""What each algo's learner declares; every learner class's `capabilities` is its entry."""

LearnerConfig = DDPGConfig | DQNConfig | TD3Config | SACConfig | GCSLConfig | PPOConfig | CoopConfig
"""A learner's section."""
AlgoConfig = DDPGConfig | DQNConfig | TD3Config | SACConfig | GCSLConfig | PPOConfig
"""A section with a discount: each learner's own, coop's DDPG's and PPO's. All but GCSL's,
which has no TD target, have a target clip (`clips_target`)."""
S = TypeVar("S")


def section_of(config: TrainConfig, cls: type[S]) -> S:
    """The run's learner section as the dataclass `cls` its learner reads."""
    section = config.learner
    if not isinstance(section, cls):
        raise TypeError(
            f"algo {config.algo} carries a {type(section).__name__} section, not a {cls.__name__}"
        )
    return section


def algo_section(config: TrainConfig) -> AlgoConfig:
    """The section whose gamma and target clip replay's targets use: the learner's own, or for
    coop its replay learner's (`learner.ddpg`)."""
    section = config.learner
    if section is None:
        raise ValueError(
            "algo auto is decided once the env is inspected (hindsight.training.defaults."
            "resolve_defaults, called by build_parts); resolve it first or give algo"
        )
    return section.ddpg if isinstance(section, CoopConfig) else section


def clips_target(section: AlgoConfig) -> bool:
    """Whether the section's learner clips its TD (or value) targets; GCSL has none."""
    return not isinstance(section, GCSLConfig) and section.clip_target


def ppo_section(config: TrainConfig) -> PPOConfig:
    """PPO's section: the learner's own for algo ppo, `learner.ppo` for coop."""
    section = config.learner
    return section.ppo if isinstance(section, CoopConfig) else section_of(config, PPOConfig)


def check_capabilities(config: TrainConfig) -> None:
    """Refuse, in one line with its fix, an option that asks for a capability the chosen
    learner does not declare (its `LEARNERS` entry). Algo auto passes here and is
    checked again when the run is built, once the env has decided the learner."""
    if config.algo == "auto":
        return
    encoder, exploration = config.encoder, config.exploration.kind
    asked = (
        (config.replay.prioritized, Capability.TD_ERRORS, "replay.prioritized"),
        (encoder.kind == "gru", Capability.SEQUENCE_INPUT, "encoder.kind=gru"),
        (encoder.stack > 1, Capability.STACKED_INPUT, "encoder.stack > 1"),
        (exploration == "ou", Capability.NOISE_PROCESS, "exploration.kind=ou"),
        (exploration == "noisy", Capability.NOISY_ACTOR, "exploration.kind=noisy"),
        (
            config.exploration.random_steps > 0,
            Capability.OFF_POLICY,
            "exploration.random_steps > 0",
        ),
    )
    for demanded, capability, option in asked:
        if demanded and capability not in CAPABILITIES[config.algo]:
            able = ", ".join(algo for algo, has in CAPABILITIES.items() if capability in has)
            field = option.split("=")[0].split(" ")[0]
            raise checks.ConfigError(
                f"{option} is not supported with algo {config.algo}: it needs a learner that "
                f"{capability.value} ({able}); drop {field} or choose one of those algos"
            )

"""Typed, frozen run configuration.

Every number of the training recipe is a field here (no literals in the learners), with the
paper / openai-baselines `her` defaults. The resolved config of every run is written to
`config.json` beside its results and travels inside each checkpoint.
"""

from __future__ import annotations

import ast
import copy
import dataclasses
import inspect
import json
import math
import re
import textwrap
import types
import typing
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache
from typing import Any, Literal, Union

Strategy = Literal["future", "final", "episode", "random", "none"]
Algo = Literal["ddpg", "dqn", "td3", "sac", "gcsl", "ppo", "coop"]
STRATEGIES: tuple[str, ...] = typing.get_args(Strategy)
ALGOS: tuple[str, ...] = typing.get_args(Algo)
RENAMED = {
    "ddpg.polyak": "ddpg.tau = 1 - polyak (the fraction moved toward the online net)",
    "dqn.polyak": "dqn.tau = 1 - polyak (1 copies the online net)",
}
"""Keys of earlier versions: an override naming one is refused with its replacement."""


class ConfigError(ValueError):
    """A config value is invalid; the message names the field and the fix."""


@dataclass(frozen=True)
class HerConfig:
    strategy: Strategy = "future"
    """Relabel strategy: future, final, episode, random or none (no HER)."""
    replay_k: float = 4.0
    """Paper's k: relabeled goals per real goal; relabel_prob = k / (k + 1)."""
    actual_share: float = 0.0
    """Share of the relabeled goals taken from the desired goals of random stored episodes
    (mrl's `futureactual`) instead of the strategy; with k = 4, 0.5 gives real 1/5, future 2/5,
    actual 2/5 (mrl's futureactual_2_2). 0 keeps the paper's relabeling."""

    @property
    def relabel_prob(self) -> float:
        """Fraction of each minibatch that gets a hindsight goal.

        This is the one place where the paper's k (ratio of relabeled to real transitions,
        section 4.5) becomes the sample-time probability used by baselines and SB3.
        """
        if self.strategy == "none":
            return 0.0
        return self.replay_k / (self.replay_k + 1.0)

    def __post_init__(self) -> None:
        validate_section(self, "her")


@dataclass(frozen=True)
class NormalizerConfig:
    eps: float = 0.01
    """Lower bound on the standard deviation."""
    clip: float = 5.0
    """Normalised values are clipped to +-clip."""
    clip_obs: float = 200.0
    """Raw observations and goals are clipped to +-clip_obs before normalising."""

    def __post_init__(self) -> None:
        validate_section(self, "normalizer")


@dataclass(frozen=True)
class DDPGConfig:
    hidden_sizes: tuple[int, ...] = (256, 256, 256)
    """Hidden layer widths of actor and critic (ReLU)."""
    actor_lr: float = 1e-3
    """Adam learning rate of the actor."""
    critic_lr: float = 1e-3
    """Adam learning rate of the critic(s)."""
    gamma: float | None = None
    """Discount; None resolves to 1 - 1/horizon (0.98 for T = 50)."""
    tau: float = 0.05
    """Target update rate: targets move this fraction toward the online nets at each target
    update (once per cycle; baselines' polyak 0.95 is tau 0.05)."""
    action_l2: float = 1.0
    """L2 penalty on the actor's pre-scaled (tanh) output."""
    clip_target: bool = True
    """Clip the critic target to the discounted-return range of the reward range found at
    start-up ([-1/(1-gamma), 0] for -1/0 rewards); no clip where that range is unknown."""
    random_eps: float = 0.3
    """Exploration: probability of a uniform random action."""
    noise_eps: float = 0.2
    """Exploration: std of Gaussian action noise, as a fraction of the action range."""
    layer_norm: bool = False
    """LayerNorm after each hidden Linear of actor and critic (mrl's Fetch nets)."""

    def __post_init__(self) -> None:
        validate_section(self, "ddpg")


@dataclass(frozen=True)
class DQNConfig:
    hidden_sizes: tuple[int, ...] = (256,)
    """Hidden layer widths of Q(o || g, .) (ReLU); the paper's bit-flipping net is one of 256."""
    lr: float = 1e-3
    """Adam learning rate of the Q network."""
    gamma: float | None = None
    """Discount; None resolves to 1 - 1/horizon."""
    tau: float = 1.0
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
    epsilon_start: float = 1.0
    """Epsilon-greedy: probability of a uniform random action at the first step."""
    epsilon_end: float = 0.1
    """Epsilon after the decay; kept from then on."""
    epsilon_decay_steps: int = 10_000
    """Exploring env steps (per process) over which epsilon falls linearly; 0: always end."""

    def __post_init__(self) -> None:
        validate_section(self, "dqn")


@dataclass(frozen=True)
class TD3Config:
    hidden_sizes: tuple[int, ...] = (256, 256, 256)
    """Hidden layer widths of the actor and of each of the twin critics (ReLU)."""
    actor_lr: float = 1e-3
    """Adam learning rate of the actor."""
    critic_lr: float = 1e-3
    """Adam learning rate of the critic(s)."""
    gamma: float | None = None
    """Discount; None resolves to 1 - 1/horizon."""
    tau: float = 0.005
    """Soft target update fraction, applied at every delayed actor step (not per cycle)."""
    policy_delay: int = 2
    """Critic steps per actor (and target) step."""
    target_noise: float = 0.2
    """Std of the smoothing noise on target actions, in [-1, 1] action units."""
    target_noise_clip: float = 0.5
    """Smoothing noise is clipped to +-this."""
    action_l2: float = 1.0
    """L2 penalty on the actor's pre-scaled (tanh) output."""
    clip_target: bool = True
    """Clip the critic target to the discounted-return range of the reward range found at
    start-up ([-1/(1-gamma), 0] for -1/0 rewards); no clip where that range is unknown."""
    random_eps: float = 0.3
    """Exploration: probability of a uniform random action."""
    noise_eps: float = 0.2
    """Exploration: std of Gaussian action noise, as a fraction of the action range."""

    def __post_init__(self) -> None:
        validate_section(self, "td3")


@dataclass(frozen=True)
class SACConfig:
    hidden_sizes: tuple[int, ...] = (256, 256, 256)
    """Hidden layer widths of the actor and of each of the twin critics (ReLU)."""
    actor_lr: float = 1e-3
    """Adam learning rate of the actor."""
    critic_lr: float = 1e-3
    """Adam learning rate of the critic(s)."""
    alpha_lr: float = 1e-3
    """Learning rate of log(alpha), the entropy temperature."""
    gamma: float | None = None
    """Discount; None resolves to 1 - 1/horizon."""
    tau: float = 0.005
    """Soft target update fraction, applied after every critic step (not per cycle)."""
    init_alpha: float = 0.1
    """Initial entropy temperature."""
    target_entropy: float | None = None
    """Entropy the temperature aims for; None resolves to -action_dim."""
    log_std_bounds: tuple[float, ...] = (-20.0, 2.0)
    """Clamp of the actor's log standard deviation (low, high)."""
    action_l2: float = 0.0
    """L2 penalty on the squashed (pre-scaled) action; 0 by default as entropy already
    regularises the policy."""
    clip_target: bool = True
    """Clip the soft target to the discounted-return range of the reward range found at
    start-up ([-1/(1-gamma), 0] for -1/0 rewards); no clip where that range is unknown."""

    def __post_init__(self) -> None:
        validate_section(self, "sac")


@dataclass(frozen=True)
class PPOConfig:
    """PPO (Schulman et al. 2017) for Box actions, on-policy: a PPO round is one cycle, whose
    num_envs * episodes_per_cycle fresh episodes are the rollout (no replay, no HER; the
    reward is the env's compute_reward for the episode's own goal). The policy is
    tanh(x), x ~ N(mean(o || g), exp(log_std)); acting deterministically takes tanh(mean)."""

    hidden_sizes: tuple[int, ...] = (256, 256, 256)
    """Hidden layer widths of the policy mean and of the value function (ReLU); coop needs the
    mean's to equal ddpg.hidden_sizes, as the actors are copied into each other."""
    lr: float = 3e-4
    """Adam learning rate of policy, log std and value function (one optimiser)."""
    gamma: float | None = None
    """Discount; None resolves to 1 - 1/horizon."""
    gae_lambda: float = 0.95
    """lambda of GAE (Schulman et al. 2016): 0 is the one-step TD advantage, 1 Monte Carlo."""
    clip_range: float = 0.2
    """epsilon of the clipped surrogate: the ratio pi/pi_old is clipped to [1 - eps, 1 + eps]."""
    epochs: int = 10
    """Passes over each rollout."""
    minibatch_size: int = 64
    """Steps per gradient step; each epoch shuffles the rollout into minibatches of this size
    (the last one smaller)."""
    ent_coef: float = 0.0
    """Entropy bonus weight (entropy of the Gaussian before tanh); 0: none (CleanRL and SB3's
    default for continuous actions)."""
    vf_coef: float = 0.5
    """Weight of the value loss in the joint loss."""
    max_grad_norm: float = 0.5
    """Global gradient-norm clip of each step."""
    init_log_std: float = 0.0
    """Initial log std of the Gaussian (state-independent, learnt)."""
    normalize_advantage: bool = True
    """Standardise the advantages of each minibatch (mean 0, std 1)."""
    clip_target: bool = True
    """Clip the value targets (GAE returns) and bootstrap values to the discounted-return
    range of the reward range found at start-up; no clip where that range is unknown."""

    def __post_init__(self) -> None:
        validate_section(self, "ppo")


@dataclass(frozen=True)
class CoopConfig:
    """PPO+DDPG cooperation (seed 004's "cross algo cooperation"; `--algo coop`). PPO's
    sampled episodes feed its own on-policy update and DDPG+HER's replay; DDPG, the learner
    that is evaluated and checkpointed as the run's policy, learns only from them (unless
    ddpg_act_every). A round is one cycle: sync, collect, DDPG updates, PPO update, sync.
    ddpg.* configures DDPG, ppo.* PPO; the two share one input normaliser."""

    mode: Literal["v1", "v2"] = "v1"
    """v1: copy the actors one way at a time (PPO's mean <- DDPG's actor before rounds,
    DDPG's online actor <- PPO's mean after rounds; targets adapt by their soft updates).
    v2: after every swap_every-th round exchange the actors outright (DDPG's online and
    target actor take PPO's mean, PPO's mean takes DDPG's online actor; Adam moments move
    with the weights)."""
    ppo_from_ddpg_every: int = 1
    """v1: before every N-th round PPO's policy mean becomes a copy of DDPG's actor (the
    seed's every episode: a round is each env's episode). 0: never."""
    ddpg_from_ppo_every: int = 2
    """v1: after every N-th round DDPG's online actor becomes a copy of PPO's mean (the
    seed's every second PPO round). 0: never."""
    swap_every: int = 2
    """v2: after every N-th round the actors swap (the seed's every second PPO round)."""
    ddpg_act_every: int = 0
    """Every N-th round DDPG also collects one batch of episodes with its own exploration
    (ddpg.noise_eps, ddpg.random_eps) into the replay only (PPO never sees them); 0: DDPG
    never acts (the seed acted 1 round in 10 in v1 and more in v2)."""

    def __post_init__(self) -> None:
        validate_section(self, "coop")
        defaults = CoopConfig.__dataclass_fields__
        unused = (
            ("swap_every",) if self.mode == "v1" else ("ppo_from_ddpg_every", "ddpg_from_ppo_every")
        )
        for name in unused:
            if getattr(self, name) != defaults[name].default:
                raise ConfigError(
                    f"coop.{name} does nothing in coop.mode {self.mode}: drop it or set "
                    f"coop.mode={'v2' if self.mode == 'v1' else 'v1'}"
                )


@dataclass(frozen=True)
class RewardConfig:
    """Reward used when sampling (the sampler recomputes it for every, relabeled or not,
    transition, so relabeling always respects it)."""

    kind: Literal["env", "shaped"] = "env"
    """env: the env's own compute_reward; shaped: the paper's section 4.4 reward
    lambda*|g - ag_t|^p - |g - ag_t+1|^p on the achieved goals before and after the step."""
    shaped_lambda: float = 0.0
    """lambda of the shaped reward (paper: 0 or 1)."""
    shaped_p: float = 2.0
    """p of the shaped reward (paper: 1 or 2)."""
    count_bonus: float = 0.0
    """Count-based exploration: add beta / sqrt(N) for N visits of the next achieved goal's
    cell (the object position on Fetch); 0 turns it off."""
    count_cell: float = 0.05
    """Edge of the cubic cells the achieved goal is discretised into (metres on Fetch)."""

    def __post_init__(self) -> None:
        validate_section(self, "reward")


@dataclass(frozen=True)
class ReplayConfig:
    """Replay options beyond plain HER (issue 13; see docs/EXTENSIONS.md). All off by
    default: the sampler then takes its one-step path unchanged."""

    n_step: int = 1
    """Steps in the return window: the target is sum_{i<k} gamma^i r_{t+i} + gamma^k Q'(s_{t+k})
    with every reward recomputed for the sample's goal; the window stops at termination and at
    the episode's end. 1 is plain one-step TD."""
    n_step_mode: Literal["fixed", "floating", "lambda"] = "fixed"
    """fixed: k = n_step; floating: each sample draws k uniformly in [1, n_step] at every
    sampling; lambda: MHER(lambda), the lambda^(k-1)-weighted mean of the k-step targets
    k = 1..n_step (the learner bootstraps at every k)."""
    n_step_goals: Literal["all", "real"] = "all"
    """all: n-step windows for every sample; real: only for samples that kept their real goal,
    one-step for relabeled ones (their window's actions were chosen for another goal)."""
    her_max_ratio: float = 1.0
    """Cap on the share of relabeled samples in a batch (the relabel probability becomes
    min(relabel_prob, her_max_ratio)); 1 leaves HER's share as it is."""
    td_lambda: float = 0.7
    """lambda of n_step_mode = lambda (MHER(lambda)'s default)."""
    reward_mode: Literal["scalar", "per_dimension"] = "scalar"
    """scalar: the env's reward; per_dimension: a vector of D sparse rewards (0 where goal
    dimension d is reached within reward_tolerance, else -1), one critic output each; the
    actor maximises their mean. Success is still judged by the env's compute_reward."""
    reward_tolerance: float = 0.05
    """Per-dimension tolerance |achieved_d - goal_d| <= this of reward_mode per_dimension."""
    vector_reward: str | None = None
    """`module:function` (achieved_goal [B, G], goal [B, G], info) -> rewards [B, D] that
    replaces the per-dimension rule; needs reward_mode = per_dimension."""
    prioritized: bool = False
    """Prioritised replay by TD error (Schaul et al. 2016): transitions drawn with probability
    p^alpha / sum p^alpha, importance weights in the loss."""
    priority_alpha: float = 0.6
    """How much priorities count (0: uniform)."""
    priority_beta: float = 0.4
    """Importance-weight exponent ((N P(i))^-beta, normalised by the batch maximum)."""
    priority_beta_final: float | None = None
    """Anneal beta linearly from priority_beta to this over the run's planned updates
    (Schaul et al. use 1.0: unbiased by the end); unset keeps beta constant."""
    priority_eps: float = 1e-3
    """Added to |TD error| so no transition's priority falls to 0."""
    fresh_frac: float = 0.0
    """Fraction of each batch drawn uniformly from the newest episodes."""
    fresh_episodes: int = 0
    """How many of the newest episodes count as fresh; 0: one cycle's (num_envs *
    episodes_per_cycle)."""

    def __post_init__(self) -> None:
        if self.n_step < 1:
            raise ConfigError(f"replay.n_step must be >= 1 (got {self.n_step})")
        for name in ("her_max_ratio", "td_lambda", "fresh_frac"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ConfigError(f"replay.{name} must be in [0, 1] (got {getattr(self, name)})")
        if self.priority_beta_final is not None and self.priority_beta_final < 0:
            raise ConfigError(
                f"replay.priority_beta_final must be >= 0 (got {self.priority_beta_final}); "
                "1.0 anneals to unbiased weights, unset keeps priority_beta"
            )
        if self.reward_tolerance < 0 or self.priority_alpha < 0 or self.priority_beta < 0:
            raise ConfigError(
                "replay.reward_tolerance, replay.priority_alpha and replay.priority_beta must be "
                ">= 0"
            )
        if self.priority_eps <= 0 or self.fresh_episodes < 0:
            raise ConfigError("replay.priority_eps must be > 0 and replay.fresh_episodes >= 0")
        if self.vector_reward is not None and self.reward_mode != "per_dimension":
            raise ConfigError("replay.vector_reward needs replay.reward_mode = per_dimension")
        if self.vector_reward is not None and ":" not in self.vector_reward:
            raise ConfigError(
                f"replay.vector_reward must be 'module:function' (got {self.vector_reward!r})"
            )

    @property
    def windowed(self) -> bool:
        """Whether samples need a return window (anything but plain one-step TD)."""
        return self.n_step > 1


@dataclass(frozen=True)
class ExplorationConfig:
    """How DDPG and TD3 explore (issue 14); DQN keeps epsilon-greedy and SAC its own samples."""

    kind: Literal["gaussian", "ou", "noisy"] = "gaussian"
    """gaussian: N(0, noise_eps) plus random_eps uniform actions (the paper); ou: one
    Ornstein-Uhlenbeck process per env, restarted at each episode, added to the action; noisy:
    a factorised-Gaussian NoisyLinear actor (Fortunato et al.) with one noise sample (head) per
    env, evaluation and the target actor noise-free (DDPG only)."""
    ou_theta: float = 0.15
    """OU mean reversion per unit time: x += theta (0 - x) dt + sigma sqrt(dt) N(0, 1)."""
    ou_sigma: float = 0.3
    """OU noise scale, in [-1, 1] action units."""
    ou_dt: float = 1.0
    """OU time step per env step; the stationary std is sigma sqrt(dt / (2 theta dt -
    theta^2 dt^2)), sigma / sqrt(2 theta) as dt -> 0."""
    noisy_sigma0: float = 0.5
    """NoisyLinear init: sigma = noisy_sigma0 / sqrt(fan_in) (Fortunato et al.'s 0.5)."""
    noisy_renoise: Literal["all", "one_layer"] = "one_layer"
    """At each episode start re-draw the env's head noise in every layer (all) or in one layer
    only, cycling through the layers (one_layer: the seed's partial re-noise)."""

    def __post_init__(self) -> None:
        if self.ou_theta <= 0 or self.ou_dt <= 0 or self.ou_theta * self.ou_dt >= 2:
            raise ConfigError(
                "exploration.ou_theta and ou_dt must be > 0 with ou_theta * ou_dt < 2 "
                f"(got {self.ou_theta}, {self.ou_dt}); the process diverges otherwise"
            )
        if self.ou_sigma < 0 or self.noisy_sigma0 < 0:
            raise ConfigError("exploration.ou_sigma and noisy_sigma0 must be >= 0")


@dataclass(frozen=True)
class EncoderConfig:
    """How observations reach the networks (issue 14)."""

    stack: int = 1
    """Feed the last N observations (then the goal) to every network; stacks are rebuilt from
    storage indices when sampling and episode starts repeat the first observation. 1: off."""
    kind: Literal["mlp", "gru"] = "mlp"
    """mlp: the (stacked) observations feed the networks directly. gru: a GRU runs over each
    episode's observations and its hidden state, then the goal, feeds the networks (DDPG and
    TD3); trained on stored sequences with burn-in (R2D2), no hidden states stored."""
    gru_hidden: int = 64
    """Width of the GRU's hidden state (encoder.kind = gru)."""
    burn_in: int = 8
    """Steps before each trained sequence that the GRU runs without gradient, from a zero
    state, to warm its hidden state (encoder.kind = gru); >= horizon - 1 is exact."""
    sequence_length: int = 4
    """Consecutive transitions per sampled sequence, each with its own loss; gradients flow
    back through at most this many GRU steps. A minibatch holds batch_size / this many
    sequences, so longer ones make it less diverse (encoder.kind = gru)."""

    def __post_init__(self) -> None:
        if self.stack < 1:
            raise ConfigError(f"encoder.stack must be >= 1 (got {self.stack}); 1 turns it off")
        validate_section(self, "encoder")
        if self.kind == "gru" and self.stack > 1:
            raise ConfigError(
                f"encoder.kind=gru reads the observation history itself: drop encoder.stack="
                f"{self.stack}, or keep the stack with encoder.kind=mlp"
            )


@dataclass(frozen=True)
class GCSLConfig:
    """Goal-conditioned supervised learning (Ghosh et al. 2021): (s_t, a_t) relabeled with a
    goal achieved later in the same episode (the sampler's `future` goals), the policy fit by
    maximum likelihood; no critic, no reward."""

    hidden_sizes: tuple[int, ...] = (256, 256)
    """Hidden layer widths of the policy (ReLU)."""
    lr: float = 1e-3
    """Adam learning rate of the policy."""
    gamma: float | None = None
    """Only the discount the sampler attaches to samples; GCSL's loss has none."""
    clip_target: bool = False
    """GCSL has no TD target: must stay false (kept so every learner section has it)."""
    random_eps: float = 0.3
    """Exploration: probability of a uniform random action (discrete and Box actions)."""
    noise_eps: float = 0.2
    """Exploration (Box actions): std of Gaussian action noise, in [-1, 1] units."""

    def __post_init__(self) -> None:
        if self.clip_target:
            raise ConfigError("gcsl.clip_target must be false: GCSL has no TD target to clip")
        if not 0.0 <= self.random_eps <= 1.0:
            raise ConfigError(f"gcsl.random_eps must be in [0, 1] (got {self.random_eps})")


AlgoConfig = DDPGConfig | DQNConfig | TD3Config | SACConfig | GCSLConfig | PPOConfig
"""A learner's section; each has hidden_sizes, gamma and clip_target."""


@dataclass(frozen=True)
class TrainConfig:
    env_id: str = "FetchReach-v4"
    """A registered gymnasium id or a `module:Class` entry point."""
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    """Keyword arguments for the env's constructor (a JSON object on the command line)."""
    single_goal: bool = False
    """Fix the desired goal of every episode (paper section 4.3) to the one the env draws on
    reset(seed=0); needs an env that keeps its goal in `unwrapped.goal` (gymnasium-robotics)."""
    algo: Algo = "ddpg"
    """Learner: ddpg, td3, sac, ppo (Box actions), dqn (Discrete actions), gcsl (either), or
    coop (PPO explores for DDPG+HER, their actors synced; see the coop section)."""
    seed: int = 0
    """Seeds every generator of the run (numpy, torch, envs), per rank and stream."""
    total_steps: int = 100_000
    """Total env steps of training (summed over envs)."""
    time_limit_s: float | None = None
    """Stop after the first epoch that ends past this many wall seconds (None: no limit)."""
    num_envs: int = 2
    """Envs collecting in parallel; each collects one episode per cycle (rollout_batch_size)."""
    vector_mode: Literal["sync", "async"] = "sync"
    """gymnasium vector env kind: sync (one process) or async (one subprocess per env)."""
    horizon: int | None = None
    """Episode length T; None reads the env's time limit. Above the env's own time limit,
    episodes end at that limit (truncated) and are stored with their real length."""
    reward_range: tuple[float, ...] | None = None
    """Declared [low, high] of the env's compute_reward; None probes it at start-up (exact for
    sparse rewards; unknown for shaped ones, which turns TD-target clipping off)."""
    terminate_on_success: bool | None = None
    """For envs without compute_terminated: whether reaching the goal ends an episode (then
    relabeled transitions terminate when they reach their new goal). None detects it."""
    cycles_per_epoch: int = 50
    """Cycles between evaluations."""
    episodes_per_cycle: int = 1
    """Episodes each env collects per cycle (baselines: 1 with rollout_batch_size = 2)."""
    updates_per_cycle: int = 40
    """Optimisation steps per cycle (baselines' n_batches)."""
    target_update_interval: int = 0
    """Updates between target-network updates, counted within each cycle (each moves the
    targets by the learner's tau); 0: once per cycle, after its updates (the paper). Value
    travels about one step back per target update, so long episodes (rare cycles) need this:
    MountainCarContinuous, T = 999."""
    batch_size: int = 256
    """Minibatch size of each update (per rank)."""
    buffer_size: int = 1_000_000
    """Replay capacity in transitions (rounded down to whole episodes)."""
    eval_episodes: int = 10
    """Deterministic evaluation episodes after each epoch."""
    torch_threads: int = 1
    """torch intra-op threads; 1 suits small nets on few cores."""
    device: str = "cpu"
    """torch device of the learner (cpu, cuda)."""
    precision: Literal["fp32", "bf16"] = "fp32"
    """Update arithmetic of DDPG/TD3/SAC: fp32, or bf16 (autocast network forwards; weights,
    Adam state, targets and normaliser stay fp32). bf16 is used only where the hardware has
    it (AMX/AVX512-BF16 CPU, bf16 GPU); elsewhere it falls back to fp32 with a note."""
    collect_mode: Literal["sync", "process"] = "sync"
    """sync: collect, then update, in one process (exact resume). process: an actor process
    collects the next cycle's episodes with a policy snapshot while this one updates (both
    cores busy; the actor's policy is one cycle stale, logged as `policy_lag_cycles`)."""
    workers: int = 1
    """Ranks training together (torch.distributed world size). `--workers P` starts P on this
    machine; under torchrun the launcher decides and this records its world size."""
    out: str = "runs/default"
    """The run directory: config.json, progress.csv, checkpoint.pt, learning_curve.png."""
    progress: Literal["auto", "bar", "lines", "none"] = "auto"
    """Console output: auto (a live bar on a terminal, one line per epoch otherwise), bar,
    lines, or none."""
    tensorboard: bool = False
    """Also write TensorBoard event files to OUT/tensorboard (needs the tensorboard package)."""
    checkpoint_every: int = 0
    """Keep a numbered copy OUT/checkpoints/epoch_N.pt every N epochs (0: only the latest)."""
    save_storage: bool = False
    """Put the replay storage into checkpoints, so a resumed run continues bit for bit."""
    her: HerConfig = field(default_factory=HerConfig)
    normalizer: NormalizerConfig = field(default_factory=NormalizerConfig)
    ddpg: DDPGConfig = field(default_factory=DDPGConfig)
    dqn: DQNConfig = field(default_factory=DQNConfig)
    td3: TD3Config = field(default_factory=TD3Config)
    sac: SACConfig = field(default_factory=SACConfig)
    ppo: PPOConfig = field(default_factory=PPOConfig)
    coop: CoopConfig = field(default_factory=CoopConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    replay: ReplayConfig = field(default_factory=ReplayConfig)
    exploration: ExplorationConfig = field(default_factory=ExplorationConfig)
    encoder: EncoderConfig = field(default_factory=EncoderConfig)
    gcsl: GCSLConfig = field(default_factory=GCSLConfig)

    def __post_init__(self) -> None:
        check_choices(self)
        validate(self)
        check_sections_used(self)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, sort_keys=True)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrainConfig:
        return _build(cls, data, "")


def validate(config: TrainConfig) -> None:
    """The ranges of the top-level fields; each section checks its own fields when it is
    built (`validate_section`). Both read `_RULES`, the one table of every field's range;
    enum (Literal) fields are checked by `check_choices`. The buffer-vs-episode check needs
    the horizon and lives in `check_horizon`."""
    validate_section(config, "")
    check_device_name(config.device)
    if config.reward_range is not None and (
        len(config.reward_range) != 2 or config.reward_range[0] > config.reward_range[1]
    ):
        raise ConfigError(
            f"reward_range must be [low, high] with low <= high (got {list(config.reward_range)});"
            " e.g. --set reward_range=[-1,0]"
        )
    if config.horizon is not None:
        check_horizon(config, config.horizon)
    check_recurrent(config)


def check_recurrent(config: TrainConfig) -> None:
    """encoder.kind=gru trains its GRU through DDPG's or TD3's critic on uniform one-step
    sequences: other learners and replay options are refused, each with its fix."""
    if config.encoder.kind != "gru":
        return
    if config.algo not in ("ddpg", "td3"):
        raise ConfigError(
            f"encoder.kind=gru trains its GRU through a critic: use --algo ddpg or td3 "
            f"(not {config.algo}), or drop encoder.kind"
        )
    r = config.replay
    if r.windowed or r.prioritized or r.fresh_frac > 0:
        raise ConfigError(
            "encoder.kind=gru samples uniform one-step sequences: drop replay.n_step, "
            "replay.prioritized and replay.fresh_frac"
        )


def validate_section(section: Any, prefix: str) -> None:
    """Every field of one section (`prefix` "ddpg", ...; "" for the top level) in range;
    a ConfigError names the field and the fix."""
    _check_numbers_finite(section, f"{prefix}." if prefix else "")
    for key, ok, need in _RULES:
        head, _, name = key.rpartition(".")
        if head != prefix:
            continue
        value = getattr(section, name)
        if not ok(value):
            raise ConfigError(f"{key} must be {need} (got {value!r}); {_how_to_set(key)}")
    if prefix in LEARNER_SECTIONS:
        if any(w < 1 for w in section.hidden_sizes):
            raise ConfigError(
                f"{prefix}.hidden_sizes must be positive layer widths (got "
                f"{list(section.hidden_sizes)}); e.g. --set {prefix}.hidden_sizes=[256,256]"
            )
        if section.gamma == 1.0 and section.clip_target:
            raise ConfigError(
                f"{prefix}.gamma 1 makes the target clip -1/(1-gamma) infinite; use a gamma < 1 "
                f"or --set {prefix}.clip_target=false"
            )
    if prefix == "sac":
        bounds = section.log_std_bounds
        if len(bounds) != 2 or bounds[0] >= bounds[1]:
            raise ConfigError(
                f"sac.log_std_bounds must be [low, high] with low < high (got {list(bounds)}); "
                "e.g. --set sac.log_std_bounds=[-20,2]"
            )


def check_horizon(config: TrainConfig, horizon: int) -> None:
    """Ranges that depend on the episode length T (known once the env is built)."""
    if config.buffer_size < horizon:
        raise ConfigError(
            f"buffer_size {config.buffer_size} holds less than one episode of {horizon} steps; "
            f"use --set buffer_size=N with N >= {horizon} (the default is 1000000)"
        )


def check_device_name(name: str) -> None:
    """`name` must spell a torch device; whether this machine has it is checked when the
    learner is built (`hindsight.device.check_device`), so this module needs no torch."""
    if not re.fullmatch(r"cpu|cuda(:\d+)?|mps", name):
        raise ConfigError(f"device {name!r} is not a torch device; use cpu, cuda, cuda:N or mps")


def _positive(v: Any) -> bool:
    return v > 0


def _at_least(n: int) -> Callable[[Any], bool]:
    return lambda v: v >= n


def _unit(v: Any) -> bool:
    return 0.0 <= v <= 1.0


def _discount(v: Any) -> bool:
    return v is None or 0.0 < v <= 1.0


_DISCOUNT = "in (0, 1] or null (1 - 1/horizon)"
_RULES: tuple[tuple[str, Callable[[Any], bool], str], ...] = (
    ("env_id", lambda v: bool(v.strip()), "a gymnasium id or module:Class"),
    ("her.replay_k", _at_least(0), ">= 0 (0 or strategy none turns relabeling off)"),
    ("her.actual_share", lambda v: 0.0 <= v <= 1.0, "in [0, 1] (0: the paper's relabeling)"),
    ("out", lambda v: bool(v.strip()), "a directory path"),
    ("seed", _at_least(0), ">= 0"),
    ("total_steps", _at_least(1), ">= 1"),
    ("time_limit_s", lambda v: v is None or v > 0, "> 0 seconds or null (no limit)"),
    ("num_envs", _at_least(1), ">= 1"),
    ("horizon", lambda v: v is None or v >= 1, ">= 1 steps or null (the env's time limit)"),
    ("cycles_per_epoch", _at_least(1), ">= 1"),
    ("episodes_per_cycle", _at_least(1), ">= 1"),
    ("updates_per_cycle", _at_least(0), ">= 0 (0 collects without learning)"),
    ("target_update_interval", _at_least(0), ">= 0 updates (0: once per cycle)"),
    ("batch_size", _at_least(1), ">= 1"),
    ("buffer_size", _at_least(1), ">= 1 transitions"),
    ("eval_episodes", _at_least(1), ">= 1"),
    ("torch_threads", _at_least(1), ">= 1"),
    ("workers", _at_least(1), ">= 1"),
    ("checkpoint_every", _at_least(0), ">= 0 (0 keeps only the latest)"),
    ("normalizer.eps", _positive, "> 0"),
    ("normalizer.clip", _positive, "> 0"),
    ("normalizer.clip_obs", _positive, "> 0"),
    ("ddpg.actor_lr", _positive, "> 0"),
    ("ddpg.critic_lr", _positive, "> 0"),
    ("ddpg.gamma", _discount, _DISCOUNT),
    ("ddpg.tau", lambda v: 0.0 < v <= 1.0, "in (0, 1]"),
    ("ddpg.action_l2", _at_least(0), ">= 0"),
    ("ddpg.random_eps", _unit, "a probability in [0, 1]"),
    ("ddpg.noise_eps", _at_least(0), ">= 0"),
    ("dqn.lr", _positive, "> 0"),
    ("dqn.gamma", _discount, _DISCOUNT),
    ("dqn.tau", lambda v: 0.0 < v <= 1.0, "in (0, 1] (1 copies the online net)"),
    ("dqn.epsilon_start", _unit, "a probability in [0, 1]"),
    ("dqn.epsilon_end", _unit, "a probability in [0, 1]"),
    ("dqn.epsilon_decay_steps", _at_least(0), ">= 0"),
    ("td3.actor_lr", _positive, "> 0"),
    ("td3.critic_lr", _positive, "> 0"),
    ("td3.gamma", _discount, _DISCOUNT),
    ("td3.tau", lambda v: 0.0 < v <= 1.0, "in (0, 1]"),
    ("td3.policy_delay", _at_least(1), ">= 1"),
    ("td3.target_noise", _at_least(0), ">= 0"),
    ("td3.target_noise_clip", _at_least(0), ">= 0"),
    ("td3.action_l2", _at_least(0), ">= 0"),
    ("td3.random_eps", _unit, "a probability in [0, 1]"),
    ("td3.noise_eps", _at_least(0), ">= 0"),
    ("sac.actor_lr", _positive, "> 0"),
    ("sac.critic_lr", _positive, "> 0"),
    ("sac.alpha_lr", _positive, "> 0"),
    ("sac.gamma", _discount, _DISCOUNT),
    ("sac.tau", lambda v: 0.0 < v <= 1.0, "in (0, 1]"),
    ("sac.init_alpha", _positive, "> 0"),
    ("sac.action_l2", _at_least(0), ">= 0"),
    ("ppo.lr", _positive, "> 0"),
    ("ppo.gamma", _discount, _DISCOUNT),
    ("ppo.gae_lambda", _unit, "in [0, 1] (0: one-step TD advantage, 1: Monte Carlo)"),
    ("ppo.clip_range", lambda v: 0.0 < v < 1.0, "in (0, 1) (PPO's epsilon, 0.2 in the paper)"),
    ("ppo.epochs", _at_least(1), ">= 1"),
    ("ppo.minibatch_size", _at_least(1), ">= 1"),
    ("ppo.ent_coef", _at_least(0), ">= 0 (0: no entropy bonus)"),
    ("ppo.vf_coef", _positive, "> 0"),
    ("ppo.max_grad_norm", _positive, "> 0"),
    ("ppo.init_log_std", lambda v: -5.0 <= v <= 2.0, "in [-5, 2]"),
    ("coop.ppo_from_ddpg_every", _at_least(0), ">= 0 rounds (0: never)"),
    ("coop.ddpg_from_ppo_every", _at_least(0), ">= 0 rounds (0: never)"),
    ("coop.swap_every", _at_least(1), ">= 1 rounds"),
    ("coop.ddpg_act_every", _at_least(0), ">= 0 rounds (0: DDPG never acts)"),
    ("reward.shaped_p", _positive, "> 0"),
    ("reward.count_bonus", _at_least(0), ">= 0 (0 turns it off)"),
    ("reward.count_cell", _positive, "> 0"),
    ("encoder.gru_hidden", _at_least(1), ">= 1"),
    ("encoder.burn_in", _at_least(0), ">= 0 steps (0: no warm-up, the state starts at zero)"),
    ("encoder.sequence_length", _at_least(1), ">= 1 transitions"),
)


def _how_to_set(key: str) -> str:
    return f"give a value in range (--set {key}=VALUE or its flag) or leave it out for the default"


def _check_numbers_finite(node: Any, prefix: str) -> None:
    """NaN or infinity in any float field (JSON accepts both) is refused up front."""
    for f in dataclasses.fields(node):
        value = getattr(node, f.name)
        if dataclasses.is_dataclass(value):
            continue  # a section, checked when it was built
        values = value if isinstance(value, tuple) else (value,)
        if any(isinstance(v, float) and not math.isfinite(v) for v in values):
            raise ConfigError(
                f"{prefix}{f.name} must be a finite number (got {value!r}); give a finite value"
            )


def check_choices(obj: Any, prefix: str = "") -> None:
    """Every Literal-typed field holds one of its choices; the one check of enum fields,
    whether the config came from a file, the command line or a constructor."""
    hints = typing.get_type_hints(type(obj))
    for f in dataclasses.fields(obj):
        value, hint = getattr(obj, f.name), hints[f.name]
        if dataclasses.is_dataclass(hint):
            check_choices(value, f"{prefix}{f.name}.")
        elif typing.get_origin(hint) is Literal and value not in typing.get_args(hint):
            name = (prefix + f.name).removeprefix("her.")
            choices = ", ".join(typing.get_args(hint))
            raise ConfigError(f"unknown {name} {value!r}: choose one of {choices}")


LEARNER_SECTIONS = ("ddpg", "dqn", "td3", "sac", "gcsl", "ppo")
SECTIONS_READ = {"coop": ("ddpg", "ppo", "coop")}
"""The sections an algo reads when not only its own (coop: both learners and its schedule)."""


def check_sections_used(config: TrainConfig) -> None:
    """Refuse options of a learner section the chosen algo does not read (e.g. ddpg.clip_target
    on a td3 run), which would otherwise be ignored without a word."""
    read = SECTIONS_READ.get(config.algo, (config.algo,))
    for name in (*LEARNER_SECTIONS, "coop"):
        if name in read:
            continue
        section = getattr(config, name)
        default = type(section)()
        for f in dataclasses.fields(section):
            if getattr(section, f.name) != getattr(default, f.name):
                raise ConfigError(
                    f"{name}.{f.name} is set but algo is {config.algo}, which reads only "
                    f"{'.*, '.join(read)}.*: set {read[0]}.{f.name} instead (if it has one) or "
                    f"drop {name}.{f.name}"
                )


def field_docs(cls: type) -> dict[str, str]:
    """The docstrings under a dataclass's fields (the string literal after each field), so
    `--help` and the docs read them from one place."""
    return dict(_field_docs(cls))


@cache
def _field_docs(cls: type) -> tuple[tuple[str, str], ...]:
    tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    body = tree.body[0].body  # type: ignore[attr-defined]
    docs = []
    for node, following in zip(body, body[1:], strict=False):
        is_doc = isinstance(following, ast.Expr) and isinstance(following.value, ast.Constant)
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name) and is_doc:
            docs.append((node.target.id, " ".join(str(following.value.value).split())))
    return tuple(docs)


def replace(config: TrainConfig, overrides: dict[str, Any]) -> TrainConfig:
    """Return a copy with dotted-key overrides (`ddpg.tau`) applied, type-checked."""
    return with_overrides(config.to_dict(), overrides)


def with_overrides(data: dict[str, Any], overrides: dict[str, Any]) -> TrainConfig:
    """The config of the nested dict `data` (a saved config.json) with dotted-key overrides
    applied before anything is validated, so an override can fix a saved value."""
    data = copy.deepcopy(data)
    for key, value in overrides.items():
        if key in RENAMED:
            raise ConfigError(f"config key {key!r} was renamed: set {RENAMED[key]}")
        node = data
        parts = key.split(".")
        for part in parts[:-1]:
            if not isinstance(node.get(part), dict):
                raise ConfigError(f"unknown config key {key!r}; {_KEYS_HINT}")
            node = node[part]
        if parts[-1] not in node:
            raise ConfigError(f"unknown config key {key!r}; {_KEYS_HINT}")
        node[parts[-1]] = value
    return TrainConfig.from_dict(data)


_KEYS_HINT = "the keys are those of a run's config.json (e.g. ddpg.actor_lr); check the spelling"


def _build(cls: type, data: dict[str, Any], prefix: str) -> Any:
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = set(data) - names
    if unknown:
        raise ConfigError(
            f"unknown config key(s): {', '.join(prefix + u for u in sorted(unknown))}; "
            + _KEYS_HINT
        )
    kwargs = {}
    for name, value in data.items():
        hint = hints[name]
        if dataclasses.is_dataclass(hint):
            if not isinstance(value, dict):
                raise ConfigError(
                    f"{prefix}{name} must be a table of fields, got {value!r}; e.g. "
                    f"--set {prefix}{name}.FIELD=VALUE"
                )
            kwargs[name] = _build(hint, value, f"{prefix}{name}.")  # type: ignore[arg-type]
        else:
            kwargs[name] = _coerce(hint, value, prefix + name)
    return cls(**kwargs)


def _coerce(hint: Any, value: Any, key: str) -> Any:
    """Check `value` against the field type, accepting ints for floats and lists for tuples."""
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if origin is Literal:
        if value not in args:
            choices = ", ".join(map(str, args))
            raise ConfigError(
                f"unknown {key.removeprefix('her.')} {value!r}: choose one of {choices}"
            )
        return value
    if origin in (Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        return _coerce(inner[0], value, key)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{key} must be a list, got {value!r}; e.g. --set {key}=[256,256]")
        return tuple(_coerce(args[0], v, key) for v in value)
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(f'{key} must be a JSON object, got {value!r}; e.g. {{"n_bits": 8}}')
        return dict(value)
    if hint is float and isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    if hint is Any or (isinstance(hint, type) and isinstance(value, hint)):
        if hint is int and isinstance(value, bool):
            raise ConfigError(f"{key} must be an integer, got {value!r}; give a whole number")
        return value
    name = getattr(hint, "__name__", str(hint))
    raise ConfigError(f"{key} must be of type {name}, got {value!r}; give a {name} value")

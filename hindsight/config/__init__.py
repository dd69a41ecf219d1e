"""Typed, frozen run configuration.

Every number of the training recipe is a field here (no literals in the learners), with the
paper / openai-baselines `her` defaults, and declares what it may hold beside itself
(`Annotated` metadata from `hindsight.config.fields`; every gamma a `Discount`). Each section
runs the one validator, `hindsight.config.checks.check_fields`, and the named rules between its
fields when it is built; TrainConfig adds the rules across sections. The resolved config of
every run is written to `config.json` beside its results and travels inside each checkpoint;
`hindsight.config.build` turns a config.json and `--set` overrides into a TrainConfig.
"""

from __future__ import annotations

import dataclasses
import json
import typing
from dataclasses import dataclass, field
from typing import Annotated, Any, Literal

from hindsight.config import checks, migrate
from hindsight.config.build import apply_overrides, build
from hindsight.config.fields import (
    AT_LEAST_ONE,
    NON_NEGATIVE,
    POSITIVE,
    PROBABILITY,
    UNIT,
    EntryPoint,
    NonBlank,
    OneOf,
    Pair,
    Range,
    TorchDevice,
)
from hindsight.config.learners import (
    LEARNERS,
    SECTION,
    AlgoConfig,
    CoopConfig,
    DDPGConfig,
    DQNConfig,
    GCSLConfig,
    LearnerConfig,
    PPOConfig,
    SACConfig,
    TD3Config,
    check_capabilities,
)

ConfigError = checks.ConfigError
"""Raised for a bad setting; it lives in `hindsight.config.checks` and stays importable from
here, where user code that catches it has always found it."""

Strategy = Literal["future", "final", "episode", "random", "none"]
Algo = str
"""An algo: auto or the name of a registered learner (`hindsight.config.learners.LEARNERS`)."""
STRATEGIES: tuple[str, ...] = typing.get_args(Strategy)
ALGOS: tuple[str, ...] = ("auto", *LEARNERS)
__all__ = [
    "ALGOS",
    "AlgoConfig",
    "STRATEGIES",
    "Algo",
    "ConfigError",
    "CoopConfig",
    "DDPGConfig",
    "DQNConfig",
    "EncoderConfig",
    "ExplorationConfig",
    "GCSLConfig",
    "HerConfig",
    "LearnerConfig",
    "NormalizerConfig",
    "PPOConfig",
    "ReplayConfig",
    "RewardConfig",
    "SACConfig",
    "Strategy",
    "TD3Config",
    "TrainConfig",
    "replace",
    "with_overrides",
]


@dataclass(frozen=True)
class HerConfig:
    strategy: Strategy = "future"
    """Relabel strategy: future, final, episode, random or none (no HER)."""
    replay_k: Annotated[float, Range(ge=0, note="0 or strategy none turns relabeling off")] = 4.0
    """Paper's k: relabeled goals per real goal; relabel_prob = k / (k + 1)."""
    actual_share: Annotated[float, Range(ge=0, le=1, note="0: the paper's relabeling")] = 0.0
    """Share of the relabeled goals taken from the desired goals of random stored episodes
    (mrl's `futureactual`) instead of the strategy; with k = 4, 0.5 gives real 1/5, future 2/5,
    actual 2/5 (mrl's futureactual_2_2). 0 keeps the paper's relabeling."""
    max_ratio: Annotated[float, UNIT] = 1.0
    """Cap on the share of relabeled samples in a batch (the sampler's relabel probability
    becomes min(relabel_prob, max_ratio), for n-step windows of real goals); 1 leaves HER's
    share as it is."""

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
        checks.check_fields(self, "her")


@dataclass(frozen=True)
class NormalizerConfig:
    eps: Annotated[float, POSITIVE] = 0.01
    """Lower bound on the standard deviation."""
    clip: Annotated[float, POSITIVE] = 5.0
    """Normalised values are clipped to +-clip."""
    clip_obs: Annotated[float, POSITIVE] = 200.0
    """Raw observations and goals are clipped to +-clip_obs before normalising."""

    def __post_init__(self) -> None:
        checks.check_fields(self, "normalizer")


@dataclass(frozen=True)
class RewardConfig:
    """Reward used when sampling (the sampler recomputes it for every transition, relabeled
    or not, so relabeling always respects it; `residual` puts back what the env's own step
    reward holds beyond compute_reward)."""

    kind: Literal["env", "shaped"] = "env"
    """env: the env's own compute_reward; shaped: the paper's section 4.4 reward
    lambda*|g - ag_t|^p - |g - ag_t+1|^p on the achieved goals before and after the step."""
    shaped_lambda: Annotated[float, Range()] = 0.0
    """lambda of the shaped reward (paper: 0 or 1)."""
    shaped_p: Annotated[float, POSITIVE] = 2.0
    """p of the shaped reward (paper: 1 or 2)."""
    count_bonus: Annotated[float, Range(ge=0, note="0 turns it off")] = 0.0
    """Count-based exploration: add beta / sqrt(N) for N visits of the next achieved goal's
    cell (the object position on Fetch); 0 turns it off."""
    count_cell: Annotated[float, POSITIVE] = 0.05
    """Edge of the cubic cells the achieved goal is discretised into (metres on Fetch)."""
    residual: Literal["none", "real", "all", "detect"] = "detect"
    """What of the env's step reward compute_reward leaves out (the stored reward minus
    compute_reward under the stored goal: a crash penalty, a control cost) reaches the
    learner. none: every reward recomputed (the paper's HER); real: samples that keep their
    real goal take the stored reward (Stable-Baselines3's); all: relabeled samples also get
    their transition's difference added; detect: none until collected step rewards are seen
    to differ from compute_reward, then all. Needs the env's own scalar reward (no shaping,
    count bonus or per-dimension rewards)."""

    def __post_init__(self) -> None:
        checks.check_fields(self, "reward")

    @property
    def is_env_reward(self) -> bool:
        """Whether the sampler hands out the env's own reward (no shaping, no count bonus)."""
        return self.kind == "env" and self.count_bonus == 0


@dataclass(frozen=True)
class ReplayConfig:
    """Replay options beyond plain HER (see docs/extensions.md). All off by
    default: the sampler then takes its one-step path unchanged."""

    n_step: Annotated[int, AT_LEAST_ONE] = 1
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
    td_lambda: Annotated[float, UNIT] = 0.7
    """lambda of n_step_mode = lambda (MHER(lambda)'s default)."""
    reward_mode: Literal["scalar", "per_dimension"] = "scalar"
    """scalar: the env's reward; per_dimension: a vector of D sparse rewards (0 where goal
    dimension d is reached within reward_tolerance, else -1), one critic output each; the
    actor maximises their mean. Success is still judged by the env's compute_reward."""
    reward_tolerance: Annotated[float, NON_NEGATIVE] = 0.05
    """Per-dimension tolerance |achieved_d - goal_d| <= this of reward_mode per_dimension."""
    vector_reward: Annotated[str | None, EntryPoint()] = None
    """`module:function` (achieved_goal [B, G], goal [B, G], info) -> rewards [B, D] that
    replaces the per-dimension rule; needs reward_mode = per_dimension."""
    prioritized: bool = False
    """Prioritised replay by TD error (Schaul et al. 2016): transitions drawn with probability
    p^alpha / sum p^alpha, importance weights in the loss."""
    priority_alpha: Annotated[float, NON_NEGATIVE] = 0.6
    """How much priorities count (0: uniform)."""
    priority_beta: Annotated[float, NON_NEGATIVE] = 0.4
    """Importance-weight exponent ((N P(i))^-beta, normalised by the batch maximum)."""
    priority_beta_final: Annotated[float | None, Range(ge=0, none="keeps priority_beta")] = None
    """Anneal beta linearly from priority_beta to this over the run's planned updates
    (Schaul et al. use 1.0: unbiased by the end); unset keeps beta constant."""
    priority_eps: Annotated[float, POSITIVE] = 1e-3
    """Added to |TD error| so no transition's priority falls to 0."""
    fresh_frac: Annotated[float, UNIT] = 0.0
    """Fraction of each batch drawn uniformly from the newest episodes."""
    fresh_episodes: Annotated[int, Range(ge=0, note="0: one cycle's")] = 0
    """How many of the newest episodes count as fresh; 0: one cycle's (num_envs *
    episodes_per_cycle)."""
    movement_share: Annotated[float, UNIT] = 0.0
    """Fraction of each batch drawn from episodes in proportion to how far their achieved goal
    moved (per-step moves clipped at movement_clip), the rest uniformly: episodes in which the
    agent changed what it is judged on (an object it pushed) are replayed more, as in
    energy-based prioritisation (Zhao & Tresp 2018). 0: off."""
    movement_clip: Annotated[float, Range(gt=0, unit="env units")] = 0.05
    """Largest per-step move of the achieved goal that counts toward an episode's movement
    (env units), so a falling object does not take over the draws."""

    def __post_init__(self) -> None:
        checks.check_fields(self, "replay")
        checks.check_vector_reward(self.vector_reward, self.reward_mode)
        checks.check_draw_shares(self.prioritized, self.fresh_frac, self.movement_share)

    @property
    def windowed(self) -> bool:
        """Whether samples need a return window (anything but plain one-step TD)."""
        return self.n_step > 1


@dataclass(frozen=True)
class ExplorationConfig:
    """How DDPG and TD3 explore; DQN keeps epsilon-greedy and SAC its own samples. Random
    first steps (`random_steps`) come before any off-policy learner's own exploration."""

    kind: Literal["gaussian", "ou", "noisy"] = "gaussian"
    """gaussian: N(0, noise_eps) plus random_eps uniform actions (the paper); ou: one
    Ornstein-Uhlenbeck process per env, restarted at each episode, added to the action; noisy:
    a factorised-Gaussian NoisyLinear actor (Fortunato et al.) with one noise sample (head) per
    env, evaluation and the target actor noise-free (DDPG only)."""
    ou_theta: Annotated[float, POSITIVE] = 0.15
    """OU mean reversion per unit time: x += theta (0 - x) dt + sigma sqrt(dt) N(0, 1)."""
    ou_sigma: Annotated[float, NON_NEGATIVE] = 0.3
    """OU noise scale, in [-1, 1] action units."""
    ou_dt: Annotated[float, POSITIVE] = 1.0
    """OU time step per env step; the stationary std is sigma sqrt(dt / (2 theta dt -
    theta^2 dt^2)), sigma / sqrt(2 theta) as dt -> 0."""
    noisy_sigma0: Annotated[float, NON_NEGATIVE] = 0.5
    """NoisyLinear init: sigma = noisy_sigma0 / sqrt(fan_in) (Fortunato et al.'s 0.5)."""
    noisy_renoise: Literal["all", "one_layer"] = "one_layer"
    """At each episode start re-draw the env's head noise in every layer (all) or in one layer
    only, cycling through the layers (one_layer: a partial re-noise)."""
    random_steps: Annotated[int, NON_NEGATIVE] = 0
    """Env steps at the start of a run, counted like total_steps (all envs and ranks), whose
    actions are uniform random, before the learner's own exploration takes over (TD3's
    start_timesteps); updates run on their schedule meanwhile. 0: none. Off-policy
    learners only."""

    def __post_init__(self) -> None:
        checks.check_fields(self, "exploration")
        checks.check_ou(self.ou_theta, self.ou_dt)


@dataclass(frozen=True)
class EncoderConfig:
    """How observations reach the networks."""

    stack: Annotated[int, Range(ge=1, note="1 turns it off")] = 1
    """Feed the last N observations (then the goal) to every network; stacks are rebuilt from
    storage indices when sampling and episode starts repeat the first observation. 1: off."""
    kind: Literal["mlp", "gru"] = "mlp"
    """mlp: the (stacked) observations feed the networks directly. gru: a GRU runs over each
    episode's observations and its hidden state, then the goal, feeds the networks (DDPG and
    TD3); trained on stored sequences with burn-in (R2D2), no hidden states stored."""
    gru_hidden: Annotated[int, AT_LEAST_ONE] = 64
    """Width of the GRU's hidden state (encoder.kind = gru)."""
    burn_in: Annotated[
        int, Range(ge=0, unit="steps", note="0: no warm-up, the state starts at zero")
    ] = 8
    """Steps before each trained sequence that the GRU runs without gradient, from a zero
    state, to warm its hidden state (encoder.kind = gru); >= horizon - 1 is exact."""
    sequence_length: Annotated[int, Range(ge=1, unit="transitions")] = 4
    """Consecutive transitions per sampled sequence, each with its own loss; gradients flow
    back through at most this many GRU steps. A minibatch holds batch_size / this many
    sequences, so longer ones make it less diverse (encoder.kind = gru)."""

    def __post_init__(self) -> None:
        checks.check_fields(self, "encoder")
        checks.check_gru_stack(self.kind, self.stack)


@dataclass(frozen=True)
class TrainConfig:
    env_id: Annotated[str, NonBlank("a gymnasium id or module:Class")] = "FetchReach-v4"
    """A registered gymnasium id or a `module:Class` entry point."""
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    """Keyword arguments for the env's constructor (a JSON object on the command line)."""
    single_goal: bool = False
    """Fix the desired goal of every episode (paper section 4.3) to the one the env draws on
    reset(seed=0); needs an env that keeps its goal in `unwrapped.goal` (gymnasium-robotics)."""
    grasp_start: Annotated[float, PROBABILITY] = 0.0
    """Share of training episodes that start with the box held in the gripper, the paper's aid
    for pick-and-place (section 4.1: half); Fetch envs with an object and a free gripper only.
    Evaluation episodes always start from the env's own reset."""
    algo: Annotated[Algo, OneOf(ALGOS)] = "auto"
    """Learner: ddpg, td3, sac, ppo (Box actions), dqn (Discrete actions), gcsl (either),
    coop (PPO explores for DDPG+HER, their actors synced), or auto: sac for Box actions, dqn
    for Discrete ones (benchmarks.goal_envs). Its settings are the learner section."""
    seed: Annotated[int, NON_NEGATIVE] = 0
    """Seeds every generator of the run (numpy, torch, envs), per rank and stream."""
    total_steps: Annotated[int, AT_LEAST_ONE] = 100_000
    """Total env steps of training (summed over envs)."""
    time_limit_s: Annotated[float | None, Range(gt=0, unit="seconds", none="no limit")] = None
    """Stop after the first epoch that ends past this many wall seconds (None: no limit). It
    counts the run's wall time across resumes: a resumed run past it trains nothing."""
    num_envs: Annotated[int, AT_LEAST_ONE] = 2
    """Envs collecting in parallel; each collects one episode per cycle (rollout_batch_size)."""
    vector_mode: Literal["sync", "async"] = "sync"
    """gymnasium vector env kind: sync (one process) or async (one subprocess per env)."""
    horizon: Annotated[int | None, Range(ge=1, unit="steps", none="the env's time limit")] = None
    """Episode length T; None reads the env's time limit. Above the env's own time limit,
    episodes end at that limit (truncated) and are stored with their real length."""
    reward_range: Annotated[tuple[float, ...] | None, Pair(strict=False, example="[-1,0]")] = None
    """Declared [low, high] of the env's compute_reward; None probes it at start-up (exact for
    sparse rewards; unknown for shaped ones, which turns TD-target clipping off)."""
    terminate_on_success: bool | None = None
    """For envs without compute_terminated: whether reaching the goal ends an episode (then
    relabeled transitions terminate when they reach their new goal). None detects it."""
    cycles_per_epoch: Annotated[int | None, Range(ge=1, none="about 2,000 env steps")] = None
    """Cycles between evaluations; None: as many as make about 2,000 env steps of full-length
    episodes (20 for 2 envs of T = 50; the paper's epoch is 50)."""
    episodes_per_cycle: Annotated[int, AT_LEAST_ONE] = 1
    """Episodes each env collects per cycle (baselines: 1 with rollout_batch_size = 2)."""
    updates_per_step: Annotated[
        float, Range(ge=0, unit="updates per env step", note="0 collects only")
    ] = 0.5
    """The replay ratio: updates per env step collected (per rank); each cycle makes this
    many per step it collected, fractions carried over. Used unless updates_per_cycle is set.
    Measured on benchmarks.goal_envs; 0.4 is the paper's 40 updates per 2 x 50 steps."""
    updates_per_cycle: Annotated[int | None, Range(ge=0, none="updates_per_step")] = None
    """A fixed number of optimisation steps per cycle however long its episodes (the paper's
    schedule, baselines' n_batches; the Fetch presets set 40); None: updates_per_step."""
    target_update_interval: Annotated[
        int, Range(ge=0, unit="updates", note="0: once per cycle")
    ] = 0
    """Updates between target-network updates, counted within each cycle (each moves the
    targets by the learner's tau); 0: once per cycle, after its updates (the paper). Value
    travels about one step back per target update, so long episodes (rare cycles) need this:
    MountainCarContinuous, T = 999."""
    batch_size: Annotated[int, AT_LEAST_ONE] = 256
    """Minibatch size of each update (per rank)."""
    buffer_size: Annotated[int, Range(ge=1, unit="transitions")] = 1_000_000
    """Replay capacity in transitions (rounded down to whole episodes)."""
    eval_episodes: Annotated[int, AT_LEAST_ONE] = 10
    """Deterministic evaluation episodes after each epoch."""
    torch_threads: Annotated[int, AT_LEAST_ONE] = 1
    """torch intra-op threads; 1 suits small nets on few cores."""
    device: Annotated[str, TorchDevice()] = "cpu"
    """torch device of the learner (cpu, cuda)."""
    precision: Literal["fp32", "bf16", "auto"] = "fp32"
    """Update arithmetic of DDPG/TD3/SAC: fp32, or bf16 (autocast network forwards; weights,
    Adam state, targets and normaliser stay fp32). bf16 is used only where the hardware has
    it (AMX/AVX512-BF16 CPU, bf16 GPU); elsewhere it falls back to fp32 with a note. auto:
    bf16 on a CPU with native bf16, fp32 elsewhere (GPUs included), without a note."""
    collect_mode: Literal["sync", "process"] = "sync"
    """sync: collect, then update, in one process (exact resume). process: an actor process
    collects the next cycle's episodes with a policy snapshot while this one updates (both
    cores busy; the actor's policy is one cycle stale, logged as `policy_lag_cycles`)."""
    workers: Annotated[int, AT_LEAST_ONE] = 1
    """Ranks training together (torch.distributed world size). `--workers P` starts P on this
    machine; under torchrun the launcher decides and this records its world size."""
    out: Annotated[str, NonBlank("a directory path")] = "runs/default"
    """The run directory: config.json, progress.csv, checkpoint.pt, learning_curve.png."""
    progress: Literal["auto", "bar", "lines", "none"] = "auto"
    """Console output: auto (a live bar on a terminal, one line per epoch otherwise), bar,
    lines, or none."""
    tensorboard: bool = False
    """Also write TensorBoard event files to OUT/tensorboard (needs the tensorboard package)."""
    checkpoint_every: Annotated[int, Range(ge=0, note="0 keeps only the latest")] = 0
    """Keep a numbered copy OUT/checkpoints/epoch_N.pt every N epochs (0: only the latest)."""
    save_storage: bool | None = None
    """Put the replay storage into checkpoints, so a resumed run continues bit for bit. None:
    decided at start-up, on while the storage the run can fill (full-length episodes up to
    total_steps or buffer_size) takes at most 32 MB and no numbered copies are kept."""
    her: HerConfig = field(default_factory=HerConfig)
    normalizer: NormalizerConfig = field(default_factory=NormalizerConfig)
    learner: LearnerConfig | None = None
    """The chosen learner's settings (`[learner]`, `--set learner.tau=...`): the section of
    algo's entry in the registry, its defaults where unset; None while algo is auto, until
    start-up has chosen the learner."""
    reward: RewardConfig = field(default_factory=RewardConfig)
    replay: ReplayConfig = field(default_factory=ReplayConfig)
    exploration: ExplorationConfig = field(default_factory=ExplorationConfig)
    encoder: EncoderConfig = field(default_factory=EncoderConfig)

    def __post_init__(self) -> None:
        checks.check_fields(self)
        if self.learner is None and self.algo in LEARNERS:
            object.__setattr__(self, "learner", LEARNERS[self.algo].config())
        checks.check_learner_section(
            self.algo, self.learner, LEARNERS[self.algo].config if self.algo in LEARNERS else None
        )
        if self.horizon is not None:
            checks.check_horizon(self.buffer_size, self.horizon)
        r = self.replay
        uniform_one_step = not (
            r.windowed or r.prioritized or r.fresh_frac > 0 or r.movement_share > 0
        )
        check_capabilities(self)
        checks.check_recurrent(self.encoder.kind, uniform_one_step)
        checks.check_on_policy(
            self.algo,
            collect_mode=self.collect_mode,
            workers=self.workers,
            reward_mode=r.reward_mode,
            own_reward=self.reward.is_env_reward,
        )
        checks.check_reward_sources(r.reward_mode, self.reward.is_env_reward)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, sort_keys=True)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrainConfig:
        """The config of a nested dict in the current shape (one learner section); its
        `learner` table is built as the section of its algo."""
        algo = data.get("algo", "auto")
        spec = LEARNERS.get(algo) if isinstance(algo, str) else None
        sections = {SECTION: spec.config} if spec is not None else {}
        return build(cls, data, sections=sections)  # type: ignore[no-any-return]


def replace(config: TrainConfig, overrides: dict[str, Any]) -> TrainConfig:
    """Return a copy with dotted-key overrides (`learner.tau`, `replay.n_step`) applied,
    type-checked. A new algo starts from its learner's defaults."""
    return with_overrides(config.to_dict(), overrides)


def with_overrides(data: dict[str, Any], overrides: dict[str, Any]) -> TrainConfig:
    """The config of the nested dict `data` (a saved config.json, of this version or an
    earlier one) with dotted-key overrides applied before anything is validated, so an
    override can fix a saved value. Keys of the earlier per-learner sections (`ddpg.tau`)
    are read as the learner's (`learner.tau`), with a note."""
    data = migrate.current_shape(data)
    algo = overrides.get("algo", data.get("algo", "auto"))
    overrides = migrate.current_keys(overrides, algo)
    if algo != data.get("algo"):
        data = {**data, SECTION: None}  # another learner: its own defaults
    learner_keys = [k for k in overrides if k.split(".")[0] == SECTION]
    if learner_keys:
        data = {**data, SECTION: migrate.learner_table(algo, data.get(SECTION), learner_keys)}
    return TrainConfig.from_dict(apply_overrides(data, overrides))

"""Typed, frozen run configuration.

Every number of the training recipe is a field here (no literals in the learners), with the
paper / openai-baselines `her` defaults. The resolved config of every run is written to
`config.json` beside its results and travels inside each checkpoint.
"""

from __future__ import annotations

import dataclasses
import json
import typing
from dataclasses import dataclass, field
from typing import Any, Literal

Strategy = Literal["future", "final", "episode", "random", "none"]
STRATEGIES: tuple[str, ...] = typing.get_args(Strategy)
ALGOS: tuple[str, ...] = ("ddpg",)


class ConfigError(ValueError):
    """A config value is invalid; the message names the field and the fix."""


@dataclass(frozen=True)
class HerConfig:
    strategy: str = "future"
    """Relabel strategy: future, final, episode, random or none (no HER)."""
    replay_k: float = 4.0
    """Paper's k: relabeled goals per real goal; relabel_prob = k / (k + 1)."""

    @property
    def relabel_prob(self) -> float:
        """Fraction of each minibatch that gets a hindsight goal.

        This is the one place where the paper's k (ratio of relabeled to real transitions,
        section 4.5) becomes the sample-time probability used by baselines and SB3.
        """
        if self.strategy == "none":
            return 0.0
        return self.replay_k / (self.replay_k + 1.0)


@dataclass(frozen=True)
class NormalizerConfig:
    eps: float = 0.01
    """Lower bound on the standard deviation."""
    clip: float = 5.0
    """Normalised values are clipped to +-clip."""
    clip_obs: float = 200.0
    """Raw observations and goals are clipped to +-clip_obs before normalising."""


@dataclass(frozen=True)
class DDPGConfig:
    hidden_sizes: tuple[int, ...] = (256, 256, 256)
    """Hidden layer widths of actor and critic (ReLU)."""
    actor_lr: float = 1e-3
    critic_lr: float = 1e-3
    gamma: float | None = None
    """Discount; None resolves to 1 - 1/horizon (0.98 for T = 50)."""
    polyak: float = 0.95
    """Target networks keep this fraction of their weights at each target update."""
    action_l2: float = 1.0
    """L2 penalty on the actor's pre-scaled (tanh) output."""
    clip_target: bool = True
    """Clip the critic target to [-1/(1-gamma), 0], the range of sparse -1/0 returns."""
    random_eps: float = 0.3
    """Exploration: probability of a uniform random action."""
    noise_eps: float = 0.2
    """Exploration: std of Gaussian action noise, as a fraction of the action range."""


@dataclass(frozen=True)
class TrainConfig:
    env_id: str = "FetchReach-v4"
    """A registered gymnasium id or a `module:Class` entry point."""
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    algo: str = "ddpg"
    seed: int = 0
    total_steps: int = 100_000
    """Total env steps of training (summed over envs)."""
    time_limit_s: float | None = None
    """Stop after the first epoch that ends past this many wall seconds (None: no limit)."""
    num_envs: int = 2
    """Envs collecting in parallel; each collects one episode per cycle (rollout_batch_size)."""
    vector_mode: str = "sync"
    """gymnasium vector env kind: sync (one process) or async (one subprocess per env)."""
    horizon: int | None = None
    """Episode length T; None reads the env's time limit."""
    cycles_per_epoch: int = 50
    """Cycles between evaluations."""
    episodes_per_cycle: int = 1
    """Episodes each env collects per cycle (baselines: 1 with rollout_batch_size = 2)."""
    updates_per_cycle: int = 40
    """Optimisation steps per cycle (baselines' n_batches)."""
    batch_size: int = 256
    buffer_size: int = 1_000_000
    """Replay capacity in transitions (rounded down to whole episodes)."""
    eval_episodes: int = 10
    """Deterministic evaluation episodes after each epoch."""
    torch_threads: int = 1
    """torch intra-op threads; 1 suits small nets on few cores."""
    device: str = "cpu"
    """torch device of the learner (cpu, cuda)."""
    out: str = "runs/default"
    her: HerConfig = field(default_factory=HerConfig)
    normalizer: NormalizerConfig = field(default_factory=NormalizerConfig)
    ddpg: DDPGConfig = field(default_factory=DDPGConfig)

    def __post_init__(self) -> None:
        validate(self)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, sort_keys=True)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrainConfig:
        return _build(cls, data, "")


def validate(config: TrainConfig) -> None:
    if config.her.strategy not in STRATEGIES:
        raise ConfigError(
            f"unknown strategy {config.her.strategy!r}: choose one of {', '.join(STRATEGIES)}"
        )
    if config.her.replay_k < 0:
        raise ConfigError(
            f"replay_k must be >= 0 (got {config.her.replay_k}); use 0 or strategy 'none' "
            "to turn relabeling off"
        )
    if config.algo not in ALGOS:
        raise ConfigError(f"unknown algo {config.algo!r}: choose one of {', '.join(ALGOS)}")
    if config.vector_mode not in ("sync", "async"):
        raise ConfigError(f"vector_mode must be 'sync' or 'async', not {config.vector_mode!r}")
    for name in ("num_envs", "batch_size", "cycles_per_epoch", "episodes_per_cycle"):
        if getattr(config, name) < 1:
            raise ConfigError(f"{name} must be >= 1 (got {getattr(config, name)})")
    if config.total_steps < 1:
        raise ConfigError(f"total_steps must be >= 1 (got {config.total_steps})")


def replace(config: TrainConfig, overrides: dict[str, Any]) -> TrainConfig:
    """Return a copy with dotted-key overrides (`ddpg.polyak`) applied, type-checked."""
    data = config.to_dict()
    for key, value in overrides.items():
        node = data
        parts = key.split(".")
        for part in parts[:-1]:
            if not isinstance(node.get(part), dict):
                raise ConfigError(f"unknown config key {key!r}")
            node = node[part]
        if parts[-1] not in node:
            raise ConfigError(f"unknown config key {key!r}")
        node[parts[-1]] = value
    return TrainConfig.from_dict(data)


def _build(cls: type, data: dict[str, Any], prefix: str) -> Any:
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = set(data) - names
    if unknown:
        raise ConfigError(
            f"unknown config key(s): {', '.join(prefix + u for u in sorted(unknown))}"
        )
    kwargs = {}
    for name, value in data.items():
        hint = hints[name]
        if dataclasses.is_dataclass(hint):
            if not isinstance(value, dict):
                raise ConfigError(f"{prefix}{name} must be a table of fields")
            kwargs[name] = _build(hint, value, f"{prefix}{name}.")  # type: ignore[arg-type]
        else:
            kwargs[name] = _coerce(hint, value, prefix + name)
    return cls(**kwargs)


def _coerce(hint: Any, value: Any, key: str) -> Any:
    """Check `value` against the field type, accepting ints for floats and lists for tuples."""
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)):
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        return _coerce(inner[0], value, key)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{key} must be a list, got {value!r}")
        return tuple(_coerce(args[0], v, key) for v in value)
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(f"{key} must be a JSON object, got {value!r}")
        return dict(value)
    if hint is float and isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    if hint is Any or (isinstance(hint, type) and isinstance(value, hint)):
        if hint is int and isinstance(value, bool):
            raise ConfigError(f"{key} must be an integer, got {value!r}")
        return value
    name = getattr(hint, "__name__", str(hint))
    raise ConfigError(f"{key} must be of type {name}, got {value!r}")

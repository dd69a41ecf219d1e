"""The checks of the run configuration: the one validator and the rules between fields.

Each field of `hindsight.config` declares what it may hold beside itself
(`hindsight.config.fields`: Range, Discount, ...; a Literal type names its choices).
`check_fields` is the one validator that reads those declarations, run by every section when
it is built. The rules that relate fields to each other are the named `check_*` functions
after it, each called with the values it relates; `check_horizon` needs the env's episode
length and runs once the env is inspected. What a learner can be asked for is its registry
entry's (`hindsight.config.learners.check_capabilities`). A refusal is a ConfigError that
names the key, the value, what is allowed and the fix.

Imports go one way: `hindsight.config` imports this module and `hindsight.config.fields`;
this module imports only `hindsight.config.fields`.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Collection
from dataclasses import dataclass
from functools import cache
from typing import TYPE_CHECKING, Annotated, Any, Literal, Union

from hindsight.config.fields import RULE_TYPES, Discount, FieldRule, TorchDevice

if TYPE_CHECKING:
    from _typeshed import DataclassInstance


class ConfigError(ValueError):
    """A config value is invalid; the message names the field and the fix."""


def check_device_name(name: str) -> None:
    """`name` must spell a torch device (before hindsight.device asks torch whether it exists)."""
    problem = TorchDevice().problem("device", name)
    if problem:
        raise ConfigError(problem)


@dataclass(frozen=True)
class FieldSpec:
    """What `check_fields` knows of one field: its type stripped of metadata and null."""

    name: str
    base: Any
    nullable: bool
    rules: tuple[FieldRule, ...]


@cache
def field_specs(cls: type) -> tuple[FieldSpec, ...]:
    """Each field of the dataclass `cls` with the rules its Annotated metadata declares."""
    hints = typing.get_type_hints(cls, include_extras=True)
    specs = []
    for f in dataclasses.fields(cls):
        hint, rules = hints[f.name], ()
        if typing.get_origin(hint) is Annotated:
            hint, *meta = typing.get_args(hint)
            rules = tuple(m for m in meta if isinstance(m, RULE_TYPES))
        args = typing.get_args(hint)
        nullable = typing.get_origin(hint) in (Union, types.UnionType) and type(None) in args
        if nullable:
            hint = next(a for a in args if a is not type(None))
        specs.append(FieldSpec(f.name, hint, nullable, rules))
    return tuple(specs)


def field_doc(cls: type, name: str) -> str | None:
    """The --help text a field's metadata gives it (a gamma's `Discount.doc`), or None."""
    rules = next((s.rules for s in field_specs(cls) if s.name == name), ())
    return next((r.doc for r in rules if isinstance(r, Discount)), None)


def check_fields(section: DataclassInstance, prefix: str = "") -> None:
    """The one validator: every field of one section (`prefix` "ddpg", ...; "" for the top
    level) finite where it is a number, one of its choices where it is a Literal, and within
    its declared rules; sections inside it were checked when they were built."""
    for spec in field_specs(type(section)):
        key, value = f"{prefix}.{spec.name}" if prefix else spec.name, getattr(section, spec.name)
        if dataclasses.is_dataclass(spec.base) or (value is None and spec.nullable):
            continue
        values = value if isinstance(value, tuple) else (value,)
        if any(isinstance(v, float) and not math.isfinite(v) for v in values):
            raise ConfigError(f"{key} must be a finite number (got {value!r}); give a finite value")
        if typing.get_origin(spec.base) is Literal and value not in typing.get_args(spec.base):
            choices = ", ".join(map(str, typing.get_args(spec.base)))
            raise ConfigError(
                f"unknown {key.removeprefix('her.')} {value!r}: choose one of {choices}"
            )
        for rule in spec.rules:
            problem = rule.problem(key, value)
            if problem:
                raise ConfigError(problem)


def changed_fields(section: DataclassInstance) -> list[str]:
    """The fields of a section that differ from their defaults, in field order."""
    changed = []
    for f in dataclasses.fields(section):
        factory = f.default_factory
        default = factory() if factory is not dataclasses.MISSING else f.default
        if getattr(section, f.name) != default:
            changed.append(f.name)
    return changed


# Rules within one section.


def check_discount_clip(prefix: str, gamma: float | None, clip_target: bool) -> None:
    """gamma 1 only without the target clip, whose bound r/(1-gamma) it makes infinite."""
    if gamma == 1.0 and clip_target:
        raise ConfigError(
            f"{prefix}.gamma 1 makes the target clip -1/(1-gamma) infinite; use a gamma < 1 "
            f"or --set {prefix}.clip_target=false"
        )


def check_critic_subset(prefix: str, critics: int, subset: int) -> None:
    """An ensemble's target subset is drawn from its critics, so it cannot be larger."""
    if critics > 1 and subset > critics:
        raise ConfigError(
            f"{prefix}.critic_subset {subset} is more than the {critics} critics it is drawn "
            f"from: use --set {prefix}.critic_subset=M with M <= {critics}"
        )


COOP_MODE_FIELDS = {"v1": ("ppo_from_ddpg_every", "ddpg_from_ppo_every"), "v2": ("swap_every",)}
"""The coop fields only one coop mode reads."""


def check_coop_mode(mode: str, changed: Collection[str]) -> None:
    """No schedule field of the other coop mode (it would do nothing)."""
    other = "v2" if mode == "v1" else "v1"
    for name in COOP_MODE_FIELDS[other]:
        if name in changed:
            raise ConfigError(
                f"learner.{name} does nothing in coop mode {mode}: drop it or set "
                f"learner.mode={other}"
            )


def check_vector_reward(vector_reward: str | None, reward_mode: str) -> None:
    """A vector reward function replaces the per-dimension rule, so it needs that mode."""
    if vector_reward is not None and reward_mode != "per_dimension":
        raise ConfigError("replay.vector_reward needs replay.reward_mode = per_dimension")


def check_draw_shares(prioritized: bool, fresh_frac: float, movement_share: float) -> None:
    """Movement draws replace the uniform part of a batch, so not with prioritised draws, and
    the fresh and movement shares split one batch."""
    if movement_share > 0 and prioritized:
        raise ConfigError(
            "replay.movement_share and replay.prioritized both choose what to draw: use one of them"
        )
    if fresh_frac + movement_share > 1:
        raise ConfigError(
            f"replay.fresh_frac + replay.movement_share must be <= 1 (got {fresh_frac} + "
            f"{movement_share}): they are shares of one batch"
        )


def check_ou(theta: float, dt: float) -> None:
    """An Ornstein-Uhlenbeck process that converges: theta dt < 2."""
    if theta * dt >= 2:
        raise ConfigError(
            "exploration.ou_theta and ou_dt must be > 0 with ou_theta * ou_dt < 2 "
            f"(got {theta}, {dt}); the process diverges otherwise"
        )


def check_gru_stack(kind: str, stack: int) -> None:
    """No frame stack under the GRU (it reads the history itself)."""
    if kind == "gru" and stack > 1:
        raise ConfigError(
            f"encoder.kind=gru reads the observation history itself: drop encoder.stack="
            f"{stack}, or keep the stack with encoder.kind=mlp"
        )


# Rules across sections (TrainConfig), and the one that needs the env.


def check_horizon(buffer_size: int, horizon: int) -> None:
    """A buffer of at least one episode of T steps (T is known once the env is built)."""
    if buffer_size < horizon:
        raise ConfigError(
            f"buffer_size {buffer_size} holds less than one episode of {horizon} steps; "
            f"use --set buffer_size=N with N >= {horizon} (the default is 1000000)"
        )


def check_learner_section(algo: str, section: object, expected: type | None) -> None:
    """The learner section is the one of algo's learner (`expected`), or none for algo auto."""
    if expected is None and section is not None:
        raise ConfigError(
            "learner.* is set but algo is auto, which chooses the learner at start-up: give "
            "--algo to set the learner's fields"
        )
    if expected is not None and not isinstance(section, expected):
        raise ConfigError(
            f"the learner section is a {type(section).__name__} but algo {algo} reads a "
            f"{expected.__name__}: build the config with algo {algo}'s section"
        )


def check_recurrent(encoder_kind: str, uniform_one_step: bool) -> None:
    """encoder.kind=gru trains its GRU on uniform one-step sequences: the replay options that
    change the draw or the target are refused."""
    if encoder_kind == "gru" and not uniform_one_step:
        raise ConfigError(
            "encoder.kind=gru samples uniform one-step sequences: drop replay.n_step, "
            "replay.prioritized, replay.fresh_frac and replay.movement_share"
        )


ON_POLICY = ("ppo", "coop")
"""The algos trained by the on-policy schedule, which collects in its own process."""


def check_on_policy(
    algo: str, *, collect_mode: str, workers: int, reward_mode: str, own_reward: bool
) -> None:
    """PPO's schedule (ppo, coop) learns on-policy, in one process, and (ppo) from the env's
    own reward (`own_reward`: no shaping, no count bonus). Plain observations (no stack) are
    its learners' declaration (`check_capabilities`)."""
    if algo not in ON_POLICY:
        return
    unsupported = {
        "collect_mode process": collect_mode == "process",
        "workers > 1": workers > 1,
        "replay.reward_mode per_dimension": reward_mode != "scalar",
        "reward.kind shaped or reward.count_bonus": algo == "ppo" and not own_reward,
    }
    for option, present in unsupported.items():
        if present:
            raise ConfigError(
                f"{option} is not supported with algo {algo} (PPO learns on-policy, "
                "one process, from the env's own reward and plain observations); drop it"
            )


def check_reward_sources(reward_mode: str, own_reward: bool) -> None:
    """Per-dimension rewards replace the sampler's reward: no shaping or count bonus on top."""
    if reward_mode == "per_dimension" and not own_reward:
        raise ConfigError(
            "replay.reward_mode per_dimension replaces the reward: drop reward.kind = shaped "
            "and reward.count_bonus, or use reward_mode scalar"
        )

"""Validation of the run configuration: the `_RULES` range table, the per-section checks that
the sections of `hindsight.config` run when they are built, and the cross-section checks of
`TrainConfig`. Every refusal is a ConfigError naming the field and the fix."""

from __future__ import annotations

import dataclasses
import math
import re
import typing
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Literal

if TYPE_CHECKING:
    from hindsight.config import (
        CoopConfig,
        EncoderConfig,
        ExplorationConfig,
        GCSLConfig,
        ReplayConfig,
        TrainConfig,
    )


class ConfigError(ValueError):
    """A config value is invalid; the message names the field and the fix."""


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
    check_prioritized(config)


TD_ERROR_LEARNERS = ("ddpg", "dqn", "td3", "sac")
"""The algos whose learner reports per-sample TD errors (`TDErrorSource`), which prioritised
replay needs to set the new priorities after each update."""


def check_prioritized(config: TrainConfig) -> None:
    """replay.prioritized only with a learner that reports TD errors: GCSL has no TD target,
    coop's DDPG updates go through a wrapper that reports none, and PPO keeps no replay."""
    if config.replay.prioritized and config.algo not in TD_ERROR_LEARNERS:
        raise ConfigError(
            f"replay.prioritized needs a learner that reports TD errors "
            f"({', '.join(TD_ERROR_LEARNERS)}), not {config.algo}: drop replay.prioritized "
            "or choose one of those algos"
        )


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
    if r.windowed or r.prioritized or r.fresh_frac > 0 or r.movement_share > 0:
        raise ConfigError(
            "encoder.kind=gru samples uniform one-step sequences: drop replay.n_step, "
            "replay.prioritized, replay.fresh_frac and replay.movement_share"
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
    ("cycles_per_epoch", lambda v: v is None or v >= 1, ">= 1 or null (about 2,000 env steps)"),
    ("episodes_per_cycle", _at_least(1), ">= 1"),
    ("updates_per_step", _at_least(0), ">= 0 updates per env step (0 collects only)"),
    ("updates_per_cycle", lambda v: v is None or v >= 0, ">= 0 or null (updates_per_step)"),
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
    if config.algo == "auto":  # checked again once the env has decided the learner
        return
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


def check_coop(section: CoopConfig) -> None:
    """Ranges, and no schedule field of the other coop.mode (it would do nothing)."""
    validate_section(section, "coop")
    defaults = {f.name: f.default for f in dataclasses.fields(section)}
    unused = (
        ("swap_every",) if section.mode == "v1" else ("ppo_from_ddpg_every", "ddpg_from_ppo_every")
    )
    for name in unused:
        if getattr(section, name) != defaults[name]:
            raise ConfigError(
                f"coop.{name} does nothing in coop.mode {section.mode}: drop it or set "
                f"coop.mode={'v2' if section.mode == 'v1' else 'v1'}"
            )


def check_replay(r: ReplayConfig) -> None:
    """Ranges of the replay options, and vector_reward only with per-dimension rewards."""
    if r.n_step < 1:
        raise ConfigError(f"replay.n_step must be >= 1 (got {r.n_step})")
    for name in ("her_max_ratio", "td_lambda", "fresh_frac", "movement_share"):
        if not 0.0 <= getattr(r, name) <= 1.0:
            raise ConfigError(f"replay.{name} must be in [0, 1] (got {getattr(r, name)})")
    if r.priority_beta_final is not None and r.priority_beta_final < 0:
        raise ConfigError(
            f"replay.priority_beta_final must be >= 0 (got {r.priority_beta_final}); "
            "1.0 anneals to unbiased weights, unset keeps priority_beta"
        )
    if r.reward_tolerance < 0 or r.priority_alpha < 0 or r.priority_beta < 0:
        raise ConfigError(
            "replay.reward_tolerance, replay.priority_alpha and replay.priority_beta must be >= 0"
        )
    if r.priority_eps <= 0 or r.fresh_episodes < 0:
        raise ConfigError("replay.priority_eps must be > 0 and replay.fresh_episodes >= 0")
    if r.movement_clip <= 0:
        raise ConfigError(f"replay.movement_clip must be > 0 (got {r.movement_clip})")
    if r.movement_share > 0 and r.prioritized:
        raise ConfigError(
            "replay.movement_share and replay.prioritized both choose what to draw: use one of them"
        )
    if r.fresh_frac + r.movement_share > 1:
        raise ConfigError(
            f"replay.fresh_frac + replay.movement_share must be <= 1 (got {r.fresh_frac} + "
            f"{r.movement_share}): they are shares of one batch"
        )
    if r.vector_reward is not None and r.reward_mode != "per_dimension":
        raise ConfigError("replay.vector_reward needs replay.reward_mode = per_dimension")
    if r.vector_reward is not None and ":" not in r.vector_reward:
        raise ConfigError(
            f"replay.vector_reward must be 'module:function' (got {r.vector_reward!r})"
        )


def check_exploration(e: ExplorationConfig) -> None:
    """An OU process that converges (theta dt in (0, 2)) and non-negative noise scales."""
    if e.ou_theta <= 0 or e.ou_dt <= 0 or e.ou_theta * e.ou_dt >= 2:
        raise ConfigError(
            "exploration.ou_theta and ou_dt must be > 0 with ou_theta * ou_dt < 2 "
            f"(got {e.ou_theta}, {e.ou_dt}); the process diverges otherwise"
        )
    if e.ou_sigma < 0 or e.noisy_sigma0 < 0:
        raise ConfigError("exploration.ou_sigma and noisy_sigma0 must be >= 0")


def check_encoder(e: EncoderConfig) -> None:
    """Ranges, and no frame stack under the GRU (it reads the history itself)."""
    if e.stack < 1:
        raise ConfigError(f"encoder.stack must be >= 1 (got {e.stack}); 1 turns it off")
    validate_section(e, "encoder")
    if e.kind == "gru" and e.stack > 1:
        raise ConfigError(
            f"encoder.kind=gru reads the observation history itself: drop encoder.stack="
            f"{e.stack}, or keep the stack with encoder.kind=mlp"
        )


def check_gcsl(g: GCSLConfig) -> None:
    """GCSL has no TD target (clip_target stays false) and a random_eps probability."""
    if g.clip_target:
        raise ConfigError("gcsl.clip_target must be false: GCSL has no TD target to clip")
    if not 0.0 <= g.random_eps <= 1.0:
        raise ConfigError(f"gcsl.random_eps must be in [0, 1] (got {g.random_eps})")

"""Defaults that depend on the env, decided once start-up has inspected it.

Three fields may be left to the env: `algo = auto` (the learner), `cycles_per_epoch = None`
(how often to evaluate) and `updates_per_cycle = None` (the schedule is then the replay ratio
`updates_per_step`). Presets set all three, so the tuned recipes run as they always did; an
env without a preset gets the choice measured on `benchmarks.goal_envs`, a suite of small
goal envs from other packages and written by hand (docs/own-env.md, "Defaults for your own env").
The resolved config is the run's config: it is saved to config.json, so resume and `eval`
never decide again.
"""

from __future__ import annotations

import dataclasses

from hindsight.config import TrainConfig
from hindsight.config.checks import ConfigError
from hindsight.types import GoalEnvInfo

EPOCH_STEPS = 2_000
"""Env steps per epoch (of full-length episodes) when cycles_per_epoch is None, so that an
evaluation comes as often in env steps on any horizon (20 cycles of 2 x 50 steps)."""

AUTO_ALGO_WHY = {
    "sac": "Box actions; SAC learnt every continuous task of benchmarks.goal_envs with the "
    "defaults, DDPG's deterministic start barely moved on some",
    "dqn": "Discrete actions",
}


def resolve_defaults(config: TrainConfig, info: GoalEnvInfo) -> tuple[TrainConfig, str]:
    """(the config with every env-dependent default decided, what was decided and why)."""
    changes: dict[str, object] = {}
    notes = []
    if config.algo == "auto":
        algo = "dqn" if info.discrete_actions is not None else "sac"
        changes["algo"] = algo
        notes.append(f"learner {algo} (algo auto: {AUTO_ALGO_WHY[algo]})")
    if config.cycles_per_epoch is None:
        per_cycle = config.num_envs * config.episodes_per_cycle * info.horizon
        cycles = max(1, round(EPOCH_STEPS / per_cycle))
        changes["cycles_per_epoch"] = cycles
        plural = "cycle" if cycles == 1 else "cycles"
        notes.append(
            f"{cycles} {plural} per epoch ({cycles * per_cycle:,} env steps if episodes last the "
            "horizon; the first epoch's log says how many it took)"
        )
    try:
        resolved = dataclasses.replace(config, **changes)  # type: ignore[arg-type]
    except ConfigError as exc:
        raise ConfigError(
            f"{exc} (algo auto chose {changes.get('algo')} for this env; give --algo to "
            "choose the learner yourself)"
        ) from exc
    return resolved, "; ".join(notes)


def schedule_line(config: TrainConfig) -> str:
    """How many updates a cycle makes, and which setting says so."""
    if config.updates_per_cycle is not None:
        return f"{config.updates_per_cycle} updates per cycle (updates_per_cycle)"
    return (
        f"{config.updates_per_step:g} updates per env step (replay ratio, updates_per_step; "
        "0.4 is the paper's 40 per 2 x 50 steps, and it holds for short and long episodes)"
    )

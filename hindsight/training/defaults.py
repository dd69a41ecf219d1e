"""Defaults that depend on the env, decided once start-up has inspected it.

Four fields may be left to the env: `algo = auto` (the learner), `cycles_per_epoch = None`
(how often to evaluate), `updates_per_cycle = None` (the schedule is then the replay ratio
`updates_per_step`) and `save_storage = None` (whether checkpoints hold the replay storage,
by its size). Presets set the first three, so the tuned recipes train as they always did; an
env without a preset gets the choice measured on `benchmarks.goal_envs`, a suite of small
goal envs from other packages and written by hand (docs/own-env.md, "Defaults for your own env").
The resolved config is the run's config: it is saved to config.json, so resume and `eval`
never decide again. `step_accounting` says what a cycle of the resolved schedule costs.
"""

from __future__ import annotations

import dataclasses

from hindsight.config import TrainConfig
from hindsight.config.checks import ConfigError
from hindsight.replay.storage import storage_bytes
from hindsight.types import GoalEnvInfo

EPOCH_STEPS = 2_000
"""Env steps per epoch (of full-length episodes) when cycles_per_epoch is None, so that an
evaluation comes as often in env steps on any horizon (20 cycles of 2 x 50 steps)."""

AUTO_ALGO_WHY = {
    "sac": "Box actions; SAC 3x128 met the targets of benchmarks.goal_envs' easy envs, where "
    "DDPG's deterministic start barely moved on some",
    "dqn": "Discrete actions",
}


SAVED_STORAGE_BYTES = 32_000_000
"""Replay storage up to which checkpoints hold it when save_storage is None (measured with
benchmarks.save_storage: seconds per save grow with the storage, about a second per 10 MB on
a loaded 2-core machine)."""


def save_storage_default(config: TrainConfig, info: GoalEnvInfo) -> tuple[bool, str]:
    """(whether checkpoints hold the replay storage, why): on while what the run can store
    is small, so that a resume continues the run; off for large buffers, whose saves take
    seconds each, and when numbered copies would each hold one."""
    T = info.horizon
    capacity = max(config.buffer_size // T, config.num_envs)
    episodes = min(capacity, -(-config.total_steps // T) + config.num_envs)
    row = info.obs_dim + 2 * info.goal_dim + info.action_dim
    mb = storage_bytes(episodes, T, row) / 1e6
    if config.checkpoint_every:
        return False, "save_storage off (numbered copies would each hold the replay storage)"
    if mb * 1e6 <= SAVED_STORAGE_BYTES:
        return True, f"save_storage on (the replay storage takes at most {mb:.1f} MB)"
    return False, (
        f"save_storage off (the replay storage can reach {mb:.0f} MB, too slow to save every "
        "epoch; --save-storage keeps it, and a resume says when it starts empty)"
    )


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
    if config.save_storage is None:
        changes["save_storage"], note = save_storage_default(config, info)
        notes.append(note)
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


def step_accounting(
    world_size: int, num_envs: int, episodes_per_cycle: int, horizon: int, batch_size: int | None
) -> str:
    """One line that says what a cycle costs per rank and in total, and the replay
    minibatch per rank and summed over ranks; `batch_size` None: no replay (on-policy PPO)."""
    per_rank = num_envs * episodes_per_cycle * horizon
    line = (
        f"{world_size} rank(s) x {num_envs} env(s): {per_rank} env steps per rank per cycle, "
        f"{per_rank * world_size} in total (progress.csv counts the total)"
    )
    if batch_size is None:
        return line
    return (
        f"{line}; batch {batch_size} per rank, effective batch {world_size} x {batch_size} = "
        f"{world_size * batch_size}"
    )

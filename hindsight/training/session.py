"""A run's bookkeeping around the schedule's epochs (`train.Trainer.run`): OUT locked and
prepared, the progress logger opened with the start-up lines, the actor process started and
closed, the time limit all ranks agree on, and the learning curve and the result at the end.
The schedule itself (what an epoch and a cycle do) stays in `train`.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Protocol

from hindsight.config import TrainConfig
from hindsight.runio import rundir, runlock, stopping
from hindsight.runio.checkpoint import Counters
from hindsight.runio.logger import ProgressLogger
from hindsight.runio.plots import plot_learning_curve, run_title
from hindsight.training.parts import Parts, cycle_line, startup_line, write_env_report
from hindsight.types import Run


class Trainer(Protocol):
    """What the bookkeeping reads of the schedule's trainer (`train.Trainer`), and the calls
    by which the trainer starts its own clock and actor process."""

    config: TrainConfig
    parts: Parts
    counters: Counters
    saved_row: dict[str, Any] | None
    storage_restored: bool
    clock: float

    @property
    def start(self) -> str:
        """new, overwrite or resume."""
        ...

    @property
    def out(self) -> Path: ...

    @property
    def is_main(self) -> bool: ...

    def start_clock(self) -> None: ...

    def start_actor_process(self) -> bool: ...

    def close_actor_process(self) -> None: ...


@contextmanager
def out_locked(trainer: Trainer) -> Iterator[None]:
    """OUT prepared and locked by rank 0 for the run; the lock is released however it ends."""
    try:
        if trainer.is_main:
            prepare_out(trainer)
        yield
    finally:
        runlock.release(trainer.out)


def prepare_out(trainer: Trainer) -> None:
    """Create OUT and lock it for this writer, then (new run) check it holds no run or
    (overwrite) delete the old one, all under the lock; then write config.json."""
    out = trainer.out
    out.mkdir(parents=True, exist_ok=True)
    runlock.acquire(out)
    if trainer.start != "resume":
        runlock.check_new_run(out, overwrite=trainer.start == "overwrite")
    if trainer.start == "overwrite":
        runlock.clear_run(out)
    rundir.remove_orphans(out)
    rundir.atomic_write_text(out / "config.json", trainer.config.to_json())
    write_env_report(out, trainer.config, trainer.parts)


@contextmanager
def epochs_logged(trainer: Trainer) -> Iterator[tuple[ProgressLogger, str]]:
    """The progress logger (with the start-up lines) and why nothing will be trained ('' if it
    will); the clock started, the actor process (collect_mode process) running and signals
    deferred to the next safe point, until the epochs end."""
    cfg, c = trainer.config, trainer.counters
    logger = ProgressLogger(
        trainer.out / "progress.csv",
        cfg.total_steps,
        enabled=trainer.is_main,
        progress=cfg.progress,
        tensorboard_dir=trainer.out / "tensorboard" if cfg.tensorboard else None,
        resume_epoch=c.epoch,
        saved_row=trainer.saved_row,
        resuming=trainer.start == "resume",
    )
    logger.message(cycle_line(cfg, trainer.parts))
    logger.message(startup_line(cfg, trainer.parts))
    rounded = budget_note(trainer)
    if rounded:
        logger.message(rounded)
    if c.epoch or c.cycle:
        logger.message(resume_line(trainer))
    trainer.start_clock()
    untrained = nothing_to_train(trainer, trainer.clock)
    if untrained:
        logger.message(f"nothing trained: {untrained}")
    if trainer.start_actor_process():
        logger.message("collect_mode process: an actor process collects, one cycle stale")
    if trainer.parts.learner.precision == "bf16":
        logger.message(
            "precision bf16: the updates' network forwards run in bfloat16 (native here); "
            "weights, Adam state and TD targets stay fp32"
        )
    stopping.set_hint(f"resume with: hindsight train --resume {trainer.out}")
    stopping.defer()  # a signal now asks for a stop at the next safe point
    try:
        yield logger, untrained
    finally:
        stopping.defer(False)
        logger.close()
        trainer.close_actor_process()


def budget_note(trainer: Trainer) -> str:
    """The line that says the run trains whole cycles well past total_steps ('' if it ends
    within 5% of it): the budget is checked between cycles, never inside one."""
    cfg, c, p = trainer.config, trainer.counters, trainer.parts
    cycle = p.reducer.world_size * cfg.num_envs * cfg.episodes_per_cycle * p.env_info.horizon
    left = cfg.total_steps - c.env_steps
    trained = c.env_steps + -(-left // cycle) * cycle
    if left <= 0 or trained - cfg.total_steps <= 0.05 * cfg.total_steps:
        return ""
    return (
        f"note: total_steps {cfg.total_steps} is not a whole number of cycles of {cycle} env "
        f"steps (a cycle ends early only if its episodes do): the run trains up to {trained}; "
        "a smaller --num-envs or episodes_per_cycle gives a finer budget"
    )


def resume_line(trainer: Trainer) -> str:
    """Where a resumed run continues, and whether its replay storage came back with it."""
    c = trainer.counters
    line = f"resuming at epoch {c.epoch}, {c.env_steps} env steps"
    if trainer.storage_restored:
        return line
    keep = (
        "this resume saves it from now on"
        if trainer.config.save_storage
        else "resume or train with --save-storage to keep it"
    )
    return (
        f"{line}, with an empty replay storage: the checkpoint does not hold the "
        f"{c.env_steps:,} env steps collected so far (save_storage was off); {keep}"
    )


def nothing_to_train(trainer: Trainer, start: float) -> str:
    """Why the run would train nothing now ('' if it will train): a resumed run whose
    budget or time limit is spent. time_limit_s counts the wall time of all resumes."""
    cfg, c = trainer.config, trainer.counters
    if c.env_steps >= cfg.total_steps:
        return (
            f"the run already has {c.env_steps} env steps of total_steps {cfg.total_steps}; "
            "resume with a larger --total-steps to train on"
        )
    if cfg.time_limit_s is not None and time.perf_counter() - start >= cfg.time_limit_s:
        return (
            f"the run already spent {c.wall_seconds:.0f} s of time_limit_s "
            f"{cfg.time_limit_s:g} (it counts across resumes); resume with a larger "
            "--time-limit-s to train on"
        )
    return ""


def out_of_time(trainer: Trainer) -> bool:
    limit = trainer.config.time_limit_s
    over = limit is not None and time.perf_counter() - trainer.clock >= limit
    # Clocks differ between ranks: all stop once one is over (or the rest would hang).
    return trainer.parts.reducer.mean(float(over)) > 0.0


def finish(trainer: Trainer, history: list[dict[str, float]], untrained: str) -> Run:
    """The learning curve (rank 0, if anything was trained) and the run's result."""
    out = trainer.out
    if trainer.is_main and history:
        plot_learning_curve(
            out / "progress.csv", out / "learning_curve.png", title=run_title(trainer.config)
        )
    # A resumed run that trains nothing reports its logged results, not zeros.
    logged = [h["eval_success_rate"] for h in history] or [
        float(row["eval_success_rate"]) for row in rundir.progress_rows(out / "progress.csv")
    ]
    final, best = (logged[-1], max(logged)) if logged else (0.0, 0.0)
    return Run(out, trainer.counters.env_steps, final, best, history, untrained)

"""The training schedule (paper / baselines): epochs -> cycles -> collect, store, update
-> target update; evaluate after each epoch; log, plot and checkpoint.

Data flows one way: env -> rollout -> EpisodeBatch -> storage -> sampler -> TransitionBatch
-> learner.update -> metrics -> progress.csv. The parts come built (`hindsight.parts`); this
module only decides when each is called.
"""

from __future__ import annotations

import signal
import time
from pathlib import Path
from typing import Any, Literal

import numpy as np

from hindsight import guards, rundir, runlock, stopping
from hindsight.actor_process import ActorProcess
from hindsight.algos.factory import replay_learner
from hindsight.algos.kinds import OffPolicyLearner, reports_td_errors
from hindsight.checkpoint import (
    Counters,
    load_checkpoint,
    restore_run,
    resumed_config,
    save_run,
    weights_only,
)
from hindsight.config import TrainConfig
from hindsight.logger import ProgressLogger
from hindsight.parts import Parts, build_parts, cycle_line, startup_line, write_env_report
from hindsight.plots import plot_learning_curve, run_title
from hindsight.rollout import collect_episodes, evaluate
from hindsight.seeding import derive_seed
from hindsight.types import EpisodeBatch, Reducer, RolloutStats, Run

Start = Literal["new", "overwrite", "resume"]


class Trainer:
    def __init__(self, config: TrainConfig, parts: Parts, counters: Counters | None = None):
        self.config = parts.config  # `config` with its env-dependent defaults decided
        self.parts = parts
        self.counters = counters or Counters()
        self.timings = dict.fromkeys(("collect", "sample", "update", "eval"), 0.0)
        """Seconds per phase in the current epoch (collect: waiting for the actor process)."""
        self.notes: list[str] = []  # for the log, from inside a cycle (termination detected)
        self.actor_process: ActorProcess | None = None
        self.start: Start = "new"
        """new: OUT must hold no run; overwrite: an old run there is deleted; resume."""
        self.saved_row: dict[str, Any] | None = None
        """The progress row the resumed checkpoint recorded (put back if it was torn)."""
        self._clock = 0.0
        self.collected: list[tuple[RolloutStats, int]] = []
        """This cycle's rollout figures, checked for non-finite env rewards after its
        updates (a NaN from compute_reward is then named as such first)."""

    @property
    def out(self) -> Path:
        return Path(self.config.out)

    @property
    def learner(self) -> OffPolicyLearner:
        """The learner that replay's minibatches train (coop: its DDPG)."""
        return replay_learner(self.parts.learner)

    @property
    def is_main(self) -> bool:
        """Rank 0 alone writes outputs (config, progress, checkpoints, plots)."""
        return self.parts.reducer.rank == 0

    def _seed(self, stream: str) -> int:
        return derive_seed(self.config.seed, self.parts.reducer.rank, stream)

    def collect(self) -> RolloutStats:
        """One batch of episodes -> storage; normaliser updated from their relabeled samples."""
        p, c = self.parts, self.counters
        seed = None if c.seeded else self._seed("envs")
        c.seeded = True
        actor = p.learner.policy()
        episodes, stats = collect_episodes(p.envs, actor, p.env_info, p.exploration, p.rng, seed)
        self.store(episodes)
        self.collected.append((stats, c.env_steps))
        return stats

    def store(self, episodes: EpisodeBatch) -> None:
        """Episodes -> storage; normaliser updated from their relabeled samples."""
        p, c = self.parts, self.counters
        guards.check_episodes(episodes, c.env_steps)
        rows = p.storage.add(episodes)
        p.sampler.added(p.storage, rows)
        note = p.termination.observe(episodes.terminated, episodes.success, episodes.length)
        if note:
            self.notes.append(note)
        if p.sample_reward is not None:
            p.sample_reward.observe(episodes)
        c.env_steps += episodes.num_steps * p.reducer.world_size
        sample = p.sampler.sample(p.storage, episodes.num_steps, p.rng, episodes=rows)
        stats_vec = p.learner.encoder.local_stats(sample.observation, sample.goal)
        p.learner.encoder.merge(p.reducer.sum_stats(stats_vec))

    def collect_cycle(self) -> list[float]:
        """Train success rates of this cycle's episodes, collected here (sync) or received from
        the actor process while it starts the next cycle's with a fresh snapshot (process)."""
        if self.actor_process is None:
            return [self.collect().success_rate for _ in range(self.config.episodes_per_cycle)]
        received = self.actor_process.exchange(self.parts.learner.policy().snapshot())
        for episodes, stats in received:
            self.store(episodes)
            self.collected.append((stats, self.counters.env_steps))
        return [stats.success_rate for _, stats in received]

    def train_step(self) -> dict[str, float]:
        p = self.parts
        t0 = time.perf_counter()
        batch = p.sampler.sample(p.storage, self.config.batch_size, p.rng)
        t1 = time.perf_counter()
        learner = self.learner
        metrics = learner.update(batch)
        # Prioritised replay's new priorities; a learner that reports no TD errors is refused
        # prioritised replay at start-up (parts.check_capabilities).
        if batch.transition is not None and reports_td_errors(learner):
            p.sampler.update_priorities(batch, learner.td_errors())
        guards.check_update(batch, metrics, self.counters.env_steps)
        self.timings["sample"] += t1 - t0
        self.timings["update"] += time.perf_counter() - t1
        self.counters.updates += 1
        return metrics

    def evaluate(self, episodes: int | None = None) -> RolloutStats:
        p = self.parts
        seed = self._seed("eval") if self.counters.epoch == 0 else None
        n = episodes or self.config.eval_episodes
        stats = evaluate(p.eval_envs, p.learner.policy(), p.env_info, n, p.rng, seed=seed)
        guards.check_returns(stats, self.counters.env_steps, "evaluation")
        return stats

    def run(self) -> Run:
        try:
            if self.is_main:
                self.prepare_out()
            return self._run()
        finally:
            runlock.release(self.out)

    def prepare_out(self) -> None:
        """Create OUT and lock it for this writer, then (new run) check it holds no run or
        (overwrite) delete the old one, all under the lock; then write config.json."""
        self.out.mkdir(parents=True, exist_ok=True)
        runlock.acquire(self.out)
        if self.start != "resume":
            runlock.check_new_run(self.out, overwrite=self.start == "overwrite")
        if self.start == "overwrite":
            runlock.clear_run(self.out)
        rundir.remove_orphans(self.out)
        rundir.atomic_write_text(self.out / "config.json", self.config.to_json())
        write_env_report(self.out, self.config, self.parts)

    def _run(self) -> Run:
        cfg, c = self.config, self.counters
        logger = ProgressLogger(
            self.out / "progress.csv",
            cfg.total_steps,
            enabled=self.is_main,
            progress=cfg.progress,
            tensorboard_dir=self.out / "tensorboard" if cfg.tensorboard else None,
            resume_epoch=c.epoch,
            saved_row=self.saved_row,
            resuming=self.start == "resume",
        )
        logger.message(cycle_line(cfg, self.parts))
        logger.message(startup_line(cfg, self.parts))
        if c.epoch or c.cycle:
            logger.message(f"resuming at epoch {c.epoch}, {c.env_steps} env steps")
        self._clock = time.perf_counter() - c.wall_seconds
        untrained = self._nothing_to_train(self._clock)
        if untrained:
            logger.message(f"nothing trained: {untrained}")
        history: list[dict[str, float]] = []
        if cfg.collect_mode == "process":
            snapshot = self.parts.learner.policy().snapshot()
            self.actor_process = ActorProcess(cfg, snapshot, self.parts.reducer.rank, c.epoch)
            logger.message("collect_mode process: an actor process collects, one cycle stale")
        stopping.set_hint(f"resume with: hindsight train --resume {self.out}")
        stopping.defer()  # a signal now asks for a stop at the next safe point
        try:
            while c.env_steps < cfg.total_steps and not self._out_of_time(self._clock):
                row = self.run_epoch(logger)
                row["wall_seconds"] = round(time.perf_counter() - self._clock, 3)
                history.append(row)
                logger.log(row)
                if self.is_main:
                    c.wall_seconds = row["wall_seconds"]
                    self.save(logger.last_row)
                    rundir.crash_point("saved")
                if c.env_steps < cfg.total_steps:
                    self.stop_if_asked()
        finally:
            stopping.defer(False)
            logger.close()
            if self.actor_process is not None:
                self.actor_process.close()
                self.actor_process = None
        if self.is_main and history:
            plot_learning_curve(
                self.out / "progress.csv",
                self.out / "learning_curve.png",
                title=run_title(cfg),
            )
        # A resumed run that trains nothing reports its logged results, not zeros.
        logged = [h["eval_success_rate"] for h in history] or [
            float(row["eval_success_rate"])
            for row in rundir.progress_rows(self.out / "progress.csv")
        ]
        final, best = (logged[-1], max(logged)) if logged else (0.0, 0.0)
        return Run(self.out, c.env_steps, final, best, history, untrained)

    def _nothing_to_train(self, start: float) -> str:
        """Why the run would train nothing now ('' if it will train): a resumed run whose
        budget or time limit is spent. time_limit_s counts the wall time of all resumes."""
        cfg, c = self.config, self.counters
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

    def stop_if_asked(self, logger: ProgressLogger | None = None) -> None:
        """Raise `Interrupted` if a signal asked any rank to stop; with `logger` (a stop
        between two cycles) write a checkpoint of the epoch so far first."""
        signum = stopping.requested()
        if self.parts.reducer.mean(float(signum is not None)) == 0.0:
            return
        if logger is not None and self.is_main:
            self.counters.wall_seconds = round(time.perf_counter() - self._clock, 3)
            self.save(logger.last_row)
        raise stopping.Interrupted(signum or signal.SIGINT, self.counters.env_steps)

    def run_epoch(self, logger: ProgressLogger) -> dict[str, float]:
        """cycles_per_epoch x (collect, updates, target update), then evaluate; one log row.
        A signal between two cycles stops the run there, with a checkpoint that resumes at
        the next cycle (the counters hold the epoch so far)."""
        cfg, c, p = self.config, self.counters, self.parts
        self.timings = {**dict.fromkeys(self.timings, 0.0), **c.epoch_timings}
        train_success = list(c.epoch_train_success)
        metrics: dict[str, float] = {}
        cycles = cfg.cycles_per_epoch or 1  # decided at start-up when None
        while c.cycle < cycles:
            success, metrics = self.cycle()
            train_success += success
            c.cycle += 1
            guards.check_learner(p.learner, c.env_steps)
            logger.steps(c.env_steps)
            if c.env_steps >= cfg.total_steps:
                break
            if c.cycle < cycles and self.actor_process is None:
                c.epoch_train_success, c.epoch_timings = train_success, dict(self.timings)
                rundir.crash_point("cycle")
                self.stop_if_asked(logger)
        c.cycle, c.epoch_train_success, c.epoch_timings = 0, [], {}
        for note in self.notes:
            logger.message(note)
        if self.notes and self.is_main:
            write_env_report(self.out, self.config, self.parts)
        self.notes.clear()
        t2 = time.perf_counter()
        stats = self.evaluate()
        self.timings["eval"] = time.perf_counter() - t2
        c.epoch += 1
        mean = p.reducer.mean
        return {
            "env_steps": c.env_steps,
            "wall_seconds": 0.0,
            "epoch": c.epoch,
            "eval_success_rate": mean(stats.success_rate),
            "eval_return": mean(stats.mean_return),
            "train_success_rate": mean(float(np.mean(train_success))),
            "updates": c.updates,
            **{k: round(v, 6) for k, v in {**metrics, **p.exploration.metrics()}.items()},
            **{f"time_{k}": round(v, 3) for k, v in self.timings.items()},
            **(self.actor_process.metrics() if self.actor_process else {}),
        }

    def cycle(self) -> tuple[list[float], dict[str, float]]:
        """Collect, updates, target update -> (train successes, metrics); see `onpolicy`."""
        t0 = time.perf_counter()
        steps = self.counters.env_steps
        success = self.collect_cycle()
        steps = (self.counters.env_steps - steps) // self.parts.reducer.world_size
        self.timings["collect"] += time.perf_counter() - t0
        metrics = self.update_round(steps)
        for stats, env_steps in self.collected:
            guards.check_returns(stats, env_steps, "collection")
        self.collected.clear()
        return success, metrics

    def updates_due(self, steps: int) -> int:
        """Updates for a cycle that collected `steps` env steps on this rank: updates_per_cycle,
        or the replay ratio times the steps, the fraction carried to the next cycle."""
        cfg, c = self.config, self.counters
        if cfg.updates_per_cycle is not None:
            return cfg.updates_per_cycle
        owed = c.update_credit + cfg.updates_per_step * steps
        c.update_credit = owed - int(owed)
        return int(owed)

    def update_round(self, steps: int) -> dict[str, float]:
        """The cycle's updates; the learner's `targets` (where the trainer moves them) move
        after every `target_update_interval`-th of them (counted within the cycle), or once
        after the last (0)."""
        metrics, every, targets = {}, self.config.target_update_interval, self.learner.targets
        for i in range(1, self.updates_due(steps) + 1):
            metrics = self.train_step()
            if targets is not None and every and i % every == 0:
                targets.update()
        if targets is not None and not every:
            targets.update()
        return metrics

    def _out_of_time(self, start: float) -> bool:
        limit = self.config.time_limit_s
        over = limit is not None and time.perf_counter() - start >= limit
        # Clocks differ between ranks: all stop once one is over (or the rest would hang).
        return self.parts.reducer.mean(float(over)) > 0.0

    def save(self, row: dict[str, Any] | None = None) -> Path:
        return save_run(self.out, self.config, self.parts, self.counters, row)


def make_trainer(config: TrainConfig, parts: Parts) -> Trainer:
    from hindsight.onpolicy import OnPolicyTrainer  # ppo, coop; imports this module

    off_policy = parts.learner.kind == "off_policy"
    return Trainer(config, parts) if off_policy else OnPolicyTrainer(config, parts)


def train(config: TrainConfig, reducer: Reducer | None = None, overwrite: bool = False) -> Run:
    """Train with `config`; outputs go to `config.out`, which may hold no run unless
    `overwrite` (then the old run is deleted once this one's parts are built)."""
    trainer = make_trainer(config, build_parts(config, reducer))
    trainer.start = "overwrite" if overwrite else "new"
    return trainer.run()


def train_overwriting(config: TrainConfig, reducer: Reducer | None = None) -> Run:
    """`train` with `overwrite`: a plain function, so that spawned ranks can receive it."""
    return train(config, reducer, overwrite=True)


def continue_run(config: TrainConfig, reducer: Reducer | None = None) -> Run:
    """Continue the run in `config.out` from its latest checkpoint. Every rank loads rank 0's
    weights; only rank 0 takes back the saved generator states and storage (others reseed)."""
    data = load_checkpoint(config.out)
    trainer = make_trainer(config, build_parts(config, reducer))
    rundir.check_spaces(config.out, data["env_info"], trainer.parts.env_info)
    state = data if trainer.is_main else weights_only(data)
    trainer.counters = restore_run(state, trainer.parts, config)
    trainer.start, trainer.saved_row = "resume", data.get("progress")
    return trainer.run()


def resume(
    run_dir: str | Path, overrides: dict[str, object] | None = None, reducer: Reducer | None = None
) -> Run:
    """Continue a run from its latest checkpoint. With `save_storage` the result is bit for
    bit that of an uninterrupted run; without it the replay storage restarts empty."""
    return continue_run(resumed_config(run_dir, overrides), reducer)

"""The training schedule (paper / baselines): epochs -> cycles -> collect, store, update
-> target update; evaluate after each epoch; log, plot and checkpoint.

Data flows one way: env -> rollout -> EpisodeBatch -> storage -> sampler -> TransitionBatch
-> learner.update -> metrics -> progress.csv. The parts come built (`training.parts`); this
module only decides when each is called. Starting and resuming a run is `training.runs`'s,
and the bookkeeping around the epochs (OUT, logger, result) is `training.session`'s.
"""

from __future__ import annotations

import signal
import time
from pathlib import Path
from typing import Any, Literal

import numpy as np

from hindsight.algos.factory import random_rows, replay_learner
from hindsight.algos.kinds import OffPolicyLearner, reports_td_errors
from hindsight.config import TrainConfig
from hindsight.runio import guards, rundir, stopping
from hindsight.runio.checkpoint import Counters, save_run
from hindsight.runio.logger import ProgressLogger
from hindsight.runio.ranks import rank_home
from hindsight.seeding import derive_seed
from hindsight.training import session
from hindsight.training.actor_process import ActorProcess
from hindsight.training.parts import Parts, write_env_report
from hindsight.training.rollout import collect_episodes, evaluate
from hindsight.types import EpisodeBatch, RolloutStats, Run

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
        self.storage_restored = True
        """False when a resumed run's checkpoint held no replay storage (save_storage off)."""
        self.clock = 0.0
        self.cycle_steps = 0
        """Env steps this rank stored in the cycle under way (`steps_over_ranks` sums them)."""
        self.collected: list[tuple[RolloutStats, int]] = []
        """This cycle's rollout figures, checked for non-finite env rewards after its
        updates (a NaN from compute_reward is then named as such first)."""
        self.learner: OffPolicyLearner | None = (
            None if parts.learner.kind == "on_policy" else replay_learner(parts.learner)
        )
        """The learner that replay's minibatches train (coop: its DDPG); None for PPO alone."""

    @property
    def out(self) -> Path:
        return Path(self.config.out)

    @property
    def is_main(self) -> bool:
        """Rank 0 alone writes the run's outputs (config, progress, checkpoint.pt, plots);
        every other rank writes only its own checkpoint (`runio.ranks`)."""
        return self.parts.reducer.rank == 0

    def _seed(self, stream: str) -> int:
        return derive_seed(self.config.seed, self.parts.reducer.rank, stream)

    def start_clock(self) -> None:
        """The run's clock starts where the checkpoint's wall seconds left it."""
        self.clock = time.perf_counter() - self.counters.wall_seconds

    def start_actor_process(self) -> bool:
        """With collect_mode process, start the actor process that collects from a snapshot
        of the policy; whether one started."""
        if self.config.collect_mode != "process":
            return False
        snapshot = self.parts.learner.policy().snapshot()
        rank = self.parts.reducer.rank
        rows = random_rows(self.config, self.parts.reducer.world_size, self.counters.env_steps)
        self.actor_process = ActorProcess(self.config, snapshot, rank, self.counters.epoch, rows)
        return True

    def close_actor_process(self) -> None:
        if self.actor_process is not None:
            self.actor_process.close()
            self.actor_process = None

    def collect(self) -> RolloutStats:
        """One batch of episodes -> storage; normaliser updated from their relabeled samples."""
        p, c = self.parts, self.counters
        seed = None if c.seeded else self._seed("envs")
        c.seeded = True
        rundir.crash_point("collect")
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
        self.notes += p.sampler.added(p.storage, rows)  # e.g. a termination rule detected
        self.cycle_steps += episodes.num_steps
        c.env_steps += episodes.num_steps * p.reducer.world_size  # until the cycle's sum
        sample = p.sampler.sample(p.storage, episodes.num_steps, p.rng, episodes=rows)
        p.learner.observe_inputs(sample.observation, sample.goal, p.reducer.sum_stats)

    def collect_cycle(self) -> list[float]:
        """Train success rates of this cycle's episodes, collected here (sync) or received from
        the actor process while it starts the next cycle's with a fresh snapshot (process)."""
        if self.actor_process is None:
            success = []
            for _ in range(self.config.episodes_per_cycle):
                stopping.exit_if_overdue()
                success.append(self.collect().success_rate)
            return success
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
        assert learner is not None, "PPO alone learns from its rounds, not from replay"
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
        """Epochs until total_steps (or time_limit_s), each logged by rank 0 and
        checkpointed by every rank; OUT, the logger and the result are `session`'s."""
        cfg, c = self.config, self.counters
        with session.out_locked(self):
            with session.epochs_logged(self) as (logger, untrained):
                history: list[dict[str, float]] = []
                while c.env_steps < cfg.total_steps and not session.out_of_time(self):
                    row = self.run_epoch(logger)
                    row["wall_seconds"] = round(time.perf_counter() - self.clock, 3)
                    history.append(row)
                    logger.log(row)
                    c.wall_seconds = row["wall_seconds"]
                    self.save(logger.last_row)
                    if self.is_main:
                        rundir.crash_point("saved")
                    if c.env_steps < cfg.total_steps:
                        self.stop_if_asked()
            return session.finish(self, history, untrained)

    def stop_if_asked(self, logger: ProgressLogger | None = None) -> None:
        """Raise `Interrupted` if a signal asked any rank to stop; with `logger` (a stop
        between two cycles) every rank writes a checkpoint of the epoch so far first."""
        signum = stopping.requested()
        if self.parts.reducer.mean(float(signum is not None)) == 0.0:
            return
        if logger is not None:
            self.counters.wall_seconds = round(time.perf_counter() - self.clock, 3)
            self.save(logger.last_row)
        raise stopping.Interrupted(signum or signal.SIGINT, self.counters.env_steps)

    def run_epoch(self, logger: ProgressLogger) -> dict[str, float]:
        """cycles_per_epoch x (collect, updates, target update), then evaluate; one log row.
        A signal between two cycles stops the run there, with a checkpoint that resumes at
        the next cycle (the counters hold the epoch so far); with an actor process, the
        episodes it was collecting are not stored and their steps not counted."""
        cfg, c, p = self.config, self.counters, self.parts
        self.timings = {**dict.fromkeys(self.timings, 0.0), **c.epoch_timings}
        train_success = list(c.epoch_train_success)
        metrics: dict[str, float] = {}
        cycles = cfg.cycles_per_epoch or 1  # decided at start-up when None
        first_epoch, start_steps = c.epoch == 0 and c.cycle == 0, c.env_steps
        while c.cycle < cycles:
            success, metrics = self.cycle()
            train_success += success
            c.cycle += 1
            guards.check_learner(p.learner, c.env_steps)
            logger.steps(c.env_steps)
            if c.env_steps >= cfg.total_steps:
                break
            if c.cycle < cycles:  # the actor process's cycle under way is dropped on a stop
                c.epoch_train_success, c.epoch_timings = train_success, dict(self.timings)
                rundir.crash_point("cycle")
                self.stop_if_asked(logger)
        done = c.cycle
        c.cycle, c.epoch_train_success, c.epoch_timings = 0, [], {}
        steps_note = self.epoch_steps_note(c.env_steps - start_steps, done) if first_epoch else None
        self.notes += [note for note in (steps_note, p.residual.epoch_note()) if note]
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

    def epoch_steps_note(self, steps: int, cycles: int) -> str | None:
        """The first epoch's env steps as measured over its `cycles` (fewer than
        cycles_per_epoch when the budget ended it), when episodes that ended early made them
        fewer than full-length episodes would."""
        cfg, world = self.config, self.parts.reducer.world_size
        episodes = cycles * cfg.num_envs * cfg.episodes_per_cycle * world
        full = episodes * self.parts.env_info.horizon
        if steps >= full:
            return None
        return (
            f"epoch 1 took {steps:,} env steps, not {full:,}: its {episodes:,} episodes ended "
            f"early (mean length {steps / episodes:.1f} of horizon {self.parts.env_info.horizon})"
        )

    def cycle(self) -> tuple[list[float], dict[str, float]]:
        """Collect, updates, target update -> (train successes, metrics); see `onpolicy`."""
        t0 = time.perf_counter()
        start, self.cycle_steps = self.counters.env_steps, 0
        success = self.collect_cycle()
        steps = self.steps_over_ranks(start)
        self.timings["collect"] += time.perf_counter() - t0
        metrics = self.update_round(steps)
        for stats, env_steps in self.collected:
            guards.check_returns(stats, env_steps, "collection")
        self.collected.clear()
        return success, metrics

    def steps_over_ranks(self, start: int) -> float:
        """Sum the cycle's env steps over the ranks into the run's count (which was `start`
        before the cycle) and return their mean per rank. Episodes that end early make ranks
        collect different numbers of steps, yet every rank must reach the budget's end in the
        same cycle and make the same number of updates (each is a gradient all-reduce)."""
        reducer = self.parts.reducer
        total = int(reducer.sum_stats(np.array([self.cycle_steps], np.float64))[0])
        self.counters.env_steps, self.cycle_steps = start + total, 0
        return total / reducer.world_size

    def updates_due(self, steps: float) -> int:
        """Updates for a cycle that collected `steps` env steps per rank: updates_per_cycle,
        or the replay ratio times the steps, the fraction carried to the next cycle."""
        cfg, c = self.config, self.counters
        if cfg.updates_per_cycle is not None:
            return cfg.updates_per_cycle
        owed = c.update_credit + cfg.updates_per_step * steps
        c.update_credit = owed - int(owed)
        return int(owed)

    def update_round(self, steps: float) -> dict[str, float]:
        """The cycle's updates; the learner's `targets` (where the trainer moves them) move
        after every `target_update_interval`-th of them (counted within the cycle), or once
        after the last (0)."""
        assert self.learner is not None, "PPO alone learns from its rounds, not from replay"
        metrics, every, targets = {}, self.config.target_update_interval, self.learner.targets
        for i in range(1, self.updates_due(steps) + 1):
            stopping.exit_if_overdue()
            metrics = self.train_step()
            if targets is not None and every and i % every == 0:
                targets.update()
        if targets is not None and not every:
            targets.update()
        return metrics

    def save(self, row: dict[str, Any] | None = None) -> Path:
        """This rank's checkpoint: rank 0's in OUT with the progress row it logged, rank K's
        in OUT/ranks/rank_K (its logger writes no rows, so it keeps none)."""
        home = rank_home(self.out, self.parts.reducer.rank)
        row = row if self.is_main else None
        return save_run(home, self.config, self.parts, self.counters, row)

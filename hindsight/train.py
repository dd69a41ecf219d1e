"""The training schedule (paper / baselines): epochs -> cycles -> collect, store, update
-> target update; evaluate after each epoch; log, plot and checkpoint.

Data flows one way: env -> rollout -> EpisodeBatch -> storage -> sampler -> TransitionBatch
-> learner.update -> metrics -> progress.csv.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from hindsight.algos import DDPG, DQN, SAC, TD3, Learner
from hindsight.algos.common import resolve_precision
from hindsight.checkpoint import CHECKPOINT_NAME, load_checkpoint, save_checkpoint
from hindsight.config import TrainConfig, replace
from hindsight.distributed import LocalReducer, Reducer, step_accounting
from hindsight.envs import GoalEnvInfo, inspect_goal_env, make_env, make_vector_env
from hindsight.envs.state import generator_states, restore_generator_states
from hindsight.logger import ProgressLogger
from hindsight.plots import plot_learning_curve
from hindsight.replay import EpisodeStorage, HerSampler
from hindsight.replay.rewards import build_sample_reward
from hindsight.rollout import RolloutStats, collect_episodes


@dataclass
class Run:
    out: Path
    env_steps: int
    final_success_rate: float
    best_success_rate: float
    history: list[dict[str, float]] = field(default_factory=list)


def derive_seed(seed: int, rank: int, stream: str) -> int:
    """Independent 31-bit seeds per (run seed, rank, stream). gymnasium seeds env i of a vector
    env with seed + i, so plain offsets such as seed + rank would make runs with neighbouring
    seeds share env streams; hashing through SeedSequence keeps every run and rank apart."""
    words = [seed, rank, *stream.encode()]
    return int(np.random.SeedSequence(words).generate_state(1)[0] >> 1)


def resolve_gamma(config: TrainConfig, horizon: int) -> float:
    """gamma = 1 - 1/T unless set (0.98 for the Fetch tasks' T = 50)."""
    return config.ddpg.gamma if config.ddpg.gamma is not None else 1.0 - 1.0 / horizon


def build_learner(
    config: TrainConfig, env_info: GoalEnvInfo, reducer: Reducer | None = None
) -> Learner:
    reducer = reducer or LocalReducer()
    gamma = resolve_gamma(config, env_info.horizon)
    precision = resolve_precision(config.precision, config.device)
    if config.algo == "ddpg":
        return DDPG(
            config.ddpg,
            env_info,
            gamma,
            config.normalizer,
            config.device,
            grad_hook=reducer.average_gradients,
            precision=precision,
        )
    if config.algo == "dqn":
        dqn_gamma = 1.0 - 1.0 / env_info.horizon if config.dqn.gamma is None else config.dqn.gamma
        return DQN(
            config.dqn,
            env_info,
            dqn_gamma,
            config.normalizer,
            config.device,
            grad_hook=reducer.average_gradients,
        )
    if config.algo in ("td3", "sac"):
        # Each learner has its own section (and discount); no shared base class.
        section = config.td3 if config.algo == "td3" else config.sac
        cls = TD3 if config.algo == "td3" else SAC
        off_gamma = 1.0 - 1.0 / env_info.horizon if section.gamma is None else section.gamma
        return cls(
            section,  # type: ignore[arg-type]
            env_info,
            off_gamma,
            config.normalizer,
            config.device,
            grad_hook=reducer.average_gradients,
            precision=precision,
        )
    raise ValueError(f"unknown algo {config.algo!r}")


class Trainer:
    def __init__(self, config: TrainConfig, reducer: Reducer | None = None) -> None:
        self.config = config
        self.reducer = reducer or LocalReducer()
        torch.set_num_threads(config.torch_threads)
        torch.manual_seed(derive_seed(config.seed, self.reducer.rank, "torch"))
        self.rng = np.random.default_rng(derive_seed(config.seed, self.reducer.rank, "sampling"))
        probe = make_env(config.env_id, config.env_kwargs)
        self.env_info = inspect_goal_env(probe, config.horizon)
        unwrapped: Any = probe.unwrapped
        self.envs = make_vector_env(
            config.env_id,
            config.num_envs,
            config.env_kwargs,
            config.vector_mode,
            config.single_goal,
        )
        self.eval_envs = make_vector_env(
            config.env_id,
            min(config.num_envs, config.eval_episodes),
            config.env_kwargs,
            config.vector_mode,
            config.single_goal,
        )
        T = self.env_info.horizon
        self.storage = EpisodeStorage(
            max(config.buffer_size // T, config.num_envs),
            T,
            self.env_info.obs_dim,
            self.env_info.goal_dim,
            self.env_info.action_dim,
        )
        # None keeps the env's own reward; else shaped rewards / count bonus (config.reward).
        self.sample_reward = build_sample_reward(config.reward, unwrapped.compute_reward)
        self.sampler = HerSampler(
            unwrapped.compute_reward,
            config.her.strategy,
            config.her.relabel_prob,
            getattr(unwrapped, "compute_terminated", None),
            transition_reward=self.sample_reward,
            actual_share=config.her.actual_share,
        )
        self.learner = build_learner(config, self.env_info, self.reducer)
        if self.reducer.world_size > 1:
            # Ranks are seeded apart, so their fresh networks differ: start from rank 0's.
            self.learner.load_state_dict(self.reducer.broadcast_state(self.learner.state_dict()))
        self.env_steps = 0
        self.epoch = 0
        self.updates = 0
        self._seeded = False
        self._wall_offset = 0.0
        """Wall seconds already spent before a resume."""
        self.timings = dict.fromkeys(("collect", "sample", "update", "eval"), 0.0)
        """Seconds per phase in the current epoch."""

    @property
    def out(self) -> Path:
        return Path(self.config.out)

    def collect(self) -> RolloutStats:
        """One batch of episodes -> storage; normaliser updated from their relabeled samples."""
        seed = None if self._seeded else derive_seed(self.config.seed, self.reducer.rank, "envs")
        self._seeded = True
        episodes, stats = collect_episodes(
            self.envs, self.learner, self.env_info, True, self.rng, seed
        )
        rows = self.storage.add(episodes)
        if self.sample_reward is not None:
            self.sample_reward.observe(episodes)
        self.env_steps += episodes.num_steps * self.reducer.world_size
        sample = self.sampler.sample(self.storage, episodes.num_steps, self.rng, episodes=rows)
        stats_vec = self.learner.normalizer.local_stats(sample.observation, sample.goal)
        self.learner.normalizer.merge(self.reducer.sum_stats(stats_vec))
        return stats

    def train_step(self) -> dict[str, float]:
        t0 = time.perf_counter()
        batch = self.sampler.sample(self.storage, self.config.batch_size, self.rng)
        t1 = time.perf_counter()
        metrics = self.learner.update(batch)
        self.timings["sample"] += t1 - t0
        self.timings["update"] += time.perf_counter() - t1
        self.updates += 1
        return metrics

    def evaluate(self, episodes: int | None = None) -> RolloutStats:
        return evaluate(
            self.eval_envs,
            self.learner,
            self.env_info,
            episodes or self.config.eval_episodes,
            self.rng,
            seed=derive_seed(self.config.seed, self.reducer.rank, "eval")
            if self.epoch == 0
            else None,
        )

    def run(self) -> Run:
        cfg = self.config
        is_main = self.reducer.rank == 0
        if is_main:
            self.out.mkdir(parents=True, exist_ok=True)
            (self.out / "config.json").write_text(cfg.to_json())
        logger = ProgressLogger(
            self.out / "progress.csv",
            cfg.total_steps,
            enabled=is_main,
            progress=cfg.progress,
            tensorboard_dir=self.out / "tensorboard" if cfg.tensorboard else None,
            resume_epoch=self.epoch,
        )
        logger.message(
            step_accounting(
                self.reducer.world_size,
                cfg.num_envs,
                cfg.episodes_per_cycle,
                self.env_info.horizon,
                cfg.batch_size,
            )
        )
        if self.epoch:
            logger.message(f"resuming at epoch {self.epoch}, {self.env_steps} env steps")
        start = time.perf_counter() - self._wall_offset
        history: list[dict[str, float]] = []
        try:
            while self.env_steps < cfg.total_steps and not self._out_of_time(start):
                row = self.run_epoch(logger)
                row["wall_seconds"] = round(time.perf_counter() - start, 3)
                history.append(row)
                logger.log(row)
                if is_main:
                    self._wall_offset = row["wall_seconds"]
                    self.save()
        finally:
            logger.close()
        if is_main and history:
            plot_learning_curve(
                self.out / "progress.csv",
                self.out / "learning_curve.png",
                title=f"{cfg.env_id} {cfg.algo}+HER({cfg.her.strategy})",
            )
        final = history[-1]["eval_success_rate"] if history else 0.0
        best = max((h["eval_success_rate"] for h in history), default=0.0)
        return Run(self.out, self.env_steps, final, best, history)

    def run_epoch(self, logger: ProgressLogger) -> dict[str, float]:
        """cycles_per_epoch x (collect, updates, target update), then evaluate; one log row."""
        cfg = self.config
        self.timings = dict.fromkeys(self.timings, 0.0)
        metrics: dict[str, float] = {}
        train_success = []
        for _ in range(cfg.cycles_per_epoch):
            t0 = time.perf_counter()
            for _ in range(cfg.episodes_per_cycle):
                train_success.append(self.collect().success_rate)
            self.timings["collect"] += time.perf_counter() - t0
            for _ in range(cfg.updates_per_cycle):
                metrics = self.train_step()
            self.learner.update_targets()
            logger.steps(self.env_steps)
            if self.env_steps >= cfg.total_steps:
                break
        t2 = time.perf_counter()
        stats = self.evaluate()
        self.timings["eval"] = time.perf_counter() - t2
        self.epoch += 1
        return {
            "env_steps": self.env_steps,
            "wall_seconds": 0.0,
            "epoch": self.epoch,
            "eval_success_rate": self.reducer.mean(stats.success_rate),
            "eval_return": self.reducer.mean(stats.mean_return),
            "train_success_rate": self.reducer.mean(float(np.mean(train_success))),
            "updates": self.updates,
            **{k: round(v, 6) for k, v in metrics.items()},
            **{f"time_{k}": round(v, 3) for k, v in self.timings.items()},
        }

    def _out_of_time(self, start: float) -> bool:
        limit = self.config.time_limit_s
        over = limit is not None and time.perf_counter() - start >= limit
        # Clocks differ between ranks; all stop as soon as one is over, or the rest would
        # wait forever in the next all-reduce.
        return self.reducer.mean(float(over)) > 0.0

    def save(self) -> Path:
        """The latest checkpoint (atomic), plus a numbered copy every `checkpoint_every`."""
        payload = {
            "config": cfg_dict(self.config),
            "env_info": env_info_dict(self.env_info),
            "learner": self.learner.state_dict(),
            "counters": {
                "env_steps": self.env_steps,
                "epoch": self.epoch,
                "updates": self.updates,
                "wall_seconds": self._wall_offset,
                "seeded": self._seeded,
            },
            "rng": {
                "numpy": self.rng.bit_generator.state,
                "torch": torch.get_rng_state(),
                "envs": generator_states(self.envs),
                "eval_envs": generator_states(self.eval_envs),
            },
        }
        if self.sample_reward is not None and hasattr(self.sample_reward, "state_dict"):
            payload["sample_reward"] = self.sample_reward.state_dict()
        if self.config.save_storage:
            payload["storage"] = self.storage.state_dict()
        path = save_checkpoint(self.out / CHECKPOINT_NAME, payload)
        every = self.config.checkpoint_every
        if every and self.epoch % every == 0:
            save_checkpoint(self.out / "checkpoints" / f"epoch_{self.epoch:04d}.pt", payload)
        return path

    def restore(self, data: dict[str, Any]) -> None:
        """Continue from a checkpoint's state (see `resume`)."""
        self.learner.load_state_dict(data["learner"])
        counters = data["counters"]
        self.env_steps = int(counters["env_steps"])
        self.epoch = int(counters["epoch"])
        self.updates = int(counters["updates"])
        self._wall_offset = float(counters.get("wall_seconds", 0.0))
        self._seeded = bool(counters.get("seeded", True))
        rng = data.get("rng", {})
        if "numpy" in rng:
            self.rng.bit_generator.state = rng["numpy"]
            torch.set_rng_state(rng["torch"])
        else:  # a rank other than 0: fresh streams, not a replay of this rank's first epochs
            stream = f"resume{self.epoch}"
            self.rng = np.random.default_rng(
                derive_seed(self.config.seed, self.reducer.rank, stream)
            )
            torch.manual_seed(derive_seed(self.config.seed, self.reducer.rank, "torch" + stream))
        for envs, key in ((self.envs, "envs"), (self.eval_envs, "eval_envs")):
            if not rng.get(key) or not restore_generator_states(envs, rng[key]):
                # Envs in subprocesses can't be reached: reseed them from the epoch instead.
                envs.reset(
                    seed=derive_seed(self.config.seed, self.reducer.rank, f"resume{self.epoch}")
                )
        if "sample_reward" in data and self.sample_reward is not None:
            self.sample_reward.load_state_dict(data["sample_reward"])  # type: ignore[attr-defined]
        if "storage" in data:
            self.storage.load_state_dict(data["storage"])


def evaluate(
    envs: Any,
    learner: Learner,
    env_info: GoalEnvInfo,
    episodes: int,
    rng: np.random.Generator,
    seed: int | None = None,
) -> RolloutStats:
    """`episodes` deterministic episodes, in rounds of `envs.num_envs`; success at the end."""
    parts: list[RolloutStats] = []
    while sum(len(p.success) for p in parts) < episodes:
        parts.append(collect_episodes(envs, learner, env_info, False, rng, seed)[1])
        seed = None
    return RolloutStats.concat(parts, episodes)


def cfg_dict(config: TrainConfig) -> dict[str, Any]:
    return json.loads(config.to_json())


def env_info_dict(info: GoalEnvInfo) -> dict[str, Any]:
    return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in vars(info).items()}


def train(config: TrainConfig, reducer: Reducer | None = None) -> Run:
    """Train with `config`; outputs go to `config.out`."""
    return Trainer(config, reducer).run()


def resumed_config(run_dir: str | Path, overrides: dict[str, Any] | None = None) -> TrainConfig:
    """The saved config of the run in `run_dir`, with `overrides` (e.g. total_steps) on top."""
    data = load_checkpoint(run_dir)
    saved = TrainConfig.from_dict(data["config"])
    return replace(saved, {**(overrides or {}), "out": str(run_dir)})


def continue_run(config: TrainConfig, reducer: Reducer | None = None) -> Run:
    """Continue the run in `config.out` from its latest checkpoint. Every rank loads rank 0's
    weights; only rank 0 takes back the saved generator states and storage (others reseed)."""
    data = load_checkpoint(config.out)
    trainer = Trainer(config, reducer)
    trainer.restore(data if trainer.reducer.rank == 0 else _weights_only(data))
    return trainer.run()


def resume(
    run_dir: str | Path, overrides: dict[str, Any] | None = None, reducer: Reducer | None = None
) -> Run:
    """Continue a run from its latest checkpoint. With `save_storage` the result is bit for
    bit that of an uninterrupted run; without it the replay storage restarts empty."""
    return continue_run(resumed_config(run_dir, overrides), reducer)


def _weights_only(data: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in data.items() if k not in ("rng", "storage")}

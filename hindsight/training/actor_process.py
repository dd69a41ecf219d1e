"""Collect in a second process while the learner updates (`collect_mode = "process"`).

The actor process owns its own vector env, exploration and generator; the learner process
keeps storage, sampler, normaliser updates, evaluation and checkpoints. Each cycle the learner
calls `exchange(snapshot)`: it takes the episodes the actor collected since the last call and
hands over a fresh policy snapshot (`learner.policy().snapshot()`: weights and normaliser as
CPU tensors), with which the actor at once starts the next cycle's episodes, while the learner
stores the received ones and runs its updates.

Staleness: the episodes stored at cycle c were collected with the snapshot sent at cycle c - 1,
i.e. with the weights from before cycle c - 1's updates: one cycle of updates behind the
synchronous schedule (`lag_cycles`; 0 only for the first cycle, whose snapshot is the initial
one). Runs in this mode are not bit-for-bit resumable: the actor's env and exploration streams
are not in checkpoints, and a resumed run reseeds them from the epoch.
"""

from __future__ import annotations

import ctypes
import json
import multiprocessing as mp
import os
import queue
import signal
import sys
import time
from typing import Any

import numpy as np
import torch

from hindsight.algos.factory import build_exploration
from hindsight.config import TrainConfig
from hindsight.envs import make_vector_env
from hindsight.envs.setup import open_goal_env
from hindsight.seeding import derive_seed
from hindsight.training.rollout import collect_episodes
from hindsight.types import Actor, EpisodeBatch, RolloutStats

Request = tuple[Actor, int] | None
"""(policy snapshot, its version = the learner cycles whose updates it holds), or None."""
Result = tuple[list[tuple[EpisodeBatch, RolloutStats]], int, float]
"""(episodes_per_cycle x (episodes, stats), snapshot version, seconds spent collecting)."""

JOIN_TIMEOUT_S = 30.0


def _end_with_parent(parent: int) -> None:
    """The actor ends when the learner does, whatever ends it (a kill -9 included), and
    leaves stop signals to the learner, which closes it: a Ctrl-C in the terminal reaches
    both, and only the learner speaks. Its end also lets multiprocessing's resource tracker,
    which both hold open, exit."""
    for signum in (signal.SIGINT, signal.SIGHUP):
        signal.signal(signum, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    if os.getppid() != parent:  # the learner died before prctl
        os._exit(1)


def _actor_main(
    config_json: str,
    rank: int,
    env_stream: str,
    random_rows: int | None,
    requests: Any,
    results: Any,
    parent: int,
) -> None:
    """The actor process: build envs and exploration once, then serve collect requests."""
    _end_with_parent(parent)
    config = TrainConfig.from_dict(json.loads(config_json))
    torch.set_num_threads(1)
    env_info, goal_env = open_goal_env(config)  # the same start-up as the learner's (parts.py)
    goal_env.close()
    envs = make_vector_env(
        config.env_id,
        config.num_envs,
        config.env_kwargs,
        config.vector_mode,
        config.single_goal,
        env_info,
        config.grasp_start,
    )
    exploration = build_exploration(config, env_info, random_rows)
    rng = np.random.default_rng(derive_seed(config.seed, rank, "actor"))
    seed: int | None = derive_seed(config.seed, rank, env_stream)
    try:
        while (request := requests.get()) is not None:
            actor, version = request
            start = time.perf_counter()
            batches = []
            for _ in range(config.episodes_per_cycle):
                batches.append(collect_episodes(envs, actor, env_info, exploration, rng, seed))
                seed = None
            results.put((batches, version, time.perf_counter() - start))
    finally:
        envs.close()


class ActorProcess:
    """The learner's handle on the actor process; see the module docstring."""

    def __init__(
        self,
        config: TrainConfig,
        snapshot: Actor,
        rank: int = 0,
        epoch: int = 0,
        random_rows: int | None = None,
    ):
        """`random_rows`: this actor's share of the random first steps still to come (None:
        `build_exploration`'s default, a fresh one-process run)."""
        ctx = mp.get_context("spawn")  # no fork of a process holding torch threads and envs
        self._requests: Any = ctx.Queue()
        self._results: Any = ctx.Queue()
        stream = "envs" if epoch == 0 else f"resume{epoch}"
        self._process = ctx.Process(
            target=_actor_main,
            args=(
                config.to_json(),
                rank,
                stream,
                random_rows,
                self._requests,
                self._results,
                os.getpid(),
            ),
            daemon=True,
        )
        self._process.start()
        self.cycles_done = 0
        """Learner cycles whose updates are done; the version of the next snapshot sent."""
        self.lag_cycles = 0
        """Cycles of updates between the snapshot that collected the last episodes received
        and the learner's weights when they were received."""
        self.actor_seconds = 0.0
        """Seconds the actor spent collecting, summed over the results received."""
        self._requests.put((snapshot, self.cycles_done))

    def exchange(self, snapshot: Actor) -> list[tuple[EpisodeBatch, RolloutStats]]:
        """The episodes collected since the last call (waits for them), then the actor starts
        the next cycle with `snapshot`."""
        batches, version, seconds = self._receive()
        self._requests.put((snapshot, self.cycles_done))
        self.lag_cycles = self.cycles_done - version
        self.cycles_done += 1  # the learner now runs this cycle's updates
        self.actor_seconds += seconds
        return batches

    def _receive(self) -> Result:
        while True:
            try:
                result: Result = self._results.get(timeout=5.0)
                return result
            except queue.Empty:
                if not self._process.is_alive():
                    code = self._process.exitcode or 0
                    why = (
                        f"was killed by {signal.Signals(-code).name}"
                        if code < 0
                        else f"died (exit code {code}); its traceback is above"
                    )
                    raise RuntimeError(f"the actor process {why}") from None

    def close(self) -> None:
        """Stop the actor (its last, unreceived episodes are dropped) and wait for it."""
        if self._process.is_alive():
            self._requests.put(None)
            self._process.join(JOIN_TIMEOUT_S)
        if self._process.is_alive():
            self._process.kill()
            self._process.join(JOIN_TIMEOUT_S)

    def metrics(self) -> dict[str, float]:
        """How stale the actor's policy was (cycles) and its busy seconds since last asked."""
        seconds, self.actor_seconds = self.actor_seconds, 0.0
        return {"policy_lag_cycles": self.lag_cycles, "time_actor": round(seconds, 3)}

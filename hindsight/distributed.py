"""The only place that knows about multiple processes.

The trainer talks to a `Reducer` (`hindsight.types`): gradients are averaged through the
learner's gradient hook, normaliser sums and evaluation figures through `sum_stats` / `mean`,
and rank 0's initial networks reach every rank through `broadcast_state`. A single process
uses `LocalReducer`, which leaves everything as it is; `TorchReducer` does the same over a
torch.distributed process group (gloo on CPU, nccl on GPU), as baselines does with MPI.

Processes come from `torchrun` (`process_group` reads its environment) or, on one machine,
from `spawn`, which `hindsight train --workers P` uses. No other module imports
torch.distributed.
"""

from __future__ import annotations

import ctypes
import json
import logging
import os
import pickle
import signal
import sys
import tempfile
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager, suppress
from multiprocessing import resource_tracker
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import torch
import torch.distributed as dist
import torch.multiprocessing as mp

from hindsight.config import TrainConfig, replace
from hindsight.config.checks import ConfigError
from hindsight.runio import stopping
from hindsight.types import LocalReducer, Run

T = TypeVar("T")
STOP_FILE = "stop_signal"
"""In the rendezvous folder: the first stop signal the parent forwarded to the ranks."""


class TorchReducer:
    """All-reduces over the default torch.distributed process group.

    Every call is a collective: all ranks must make the same calls in the same order, which
    the trainer's fixed schedule guarantees (it never branches on rank before a reduction).
    """

    def __init__(self, device: torch.device) -> None:
        self.rank = dist.get_rank()
        self.world_size = dist.get_world_size()
        self.device = device
        """Where the communication buffers live: cpu for gloo, this rank's GPU for nccl."""

    def average_gradients(self, params: Sequence[torch.Tensor]) -> None:
        """Replace each `.grad` by its mean over ranks, in one all-reduce of a flat buffer
        (one message per update instead of one per layer)."""
        grads: list[torch.Tensor] = []
        for p in params:
            if p.grad is None:  # ranks would disagree on the buffer layout
                raise ValueError("average_gradients needs every parameter's .grad set")
            grads.append(p.grad)
        flat = torch.cat([g.reshape(-1) for g in grads])
        dist.all_reduce(flat)
        flat.div_(self.world_size)
        offset = 0
        for g in grads:
            g.copy_(flat[offset : offset + g.numel()].view_as(g))
            offset += g.numel()

    def sum_stats(self, stats: np.ndarray) -> np.ndarray:
        """Sums over ranks, in float64 so that normaliser sums stay exact enough."""
        buf = torch.tensor(stats, dtype=torch.float64, device=self.device)
        dist.all_reduce(buf)
        return buf.cpu().numpy()

    def mean(self, value: float) -> float:
        buf = torch.tensor([value], dtype=torch.float64, device=self.device)
        dist.all_reduce(buf)
        return float(buf.item()) / self.world_size

    def broadcast_state(self, state: dict[str, Any]) -> dict[str, Any]:
        """Rank 0's `state` on every rank. Ranks are seeded differently, so their freshly
        built networks differ; loading this once makes them equal, and averaged gradients
        keep them equal. Tensors travel on the CPU so each rank loads onto its own device."""
        box = [_to_cpu(state) if self.rank == 0 else None]
        dist.broadcast_object_list(box, src=0)
        received = box[0]
        assert isinstance(received, dict)
        return received


def launched_by_torchrun() -> bool:
    """torchrun (and other launchers of torch.distributed) export these to every rank."""
    return "RANK" in os.environ and "WORLD_SIZE" in os.environ


def backend_for(device: str) -> str:
    return "nccl" if torch.device(device).type == "cuda" else "gloo"


@contextmanager
def process_group(
    device: str,
    init_method: str | None = None,
    rank: int | None = None,
    world_size: int | None = None,
) -> Iterator[TorchReducer]:
    """Join the process group for the learner's `device`; leave it on exit.

    Without arguments the rendezvous comes from torchrun's environment (env://); `spawn`
    passes a file rendezvous and the rank explicitly. With nccl each rank takes the GPU of
    its local rank, so `--device cuda` means "my GPU" on every rank.
    """
    backend = backend_for(device)
    comm_device = torch.device("cpu")
    if backend == "nccl":
        local_rank = int(os.environ.get("LOCAL_RANK", rank or 0))
        if local_rank >= torch.cuda.device_count():
            raise ConfigError(
                f"rank with local rank {local_rank} has no GPU of its own "
                f"({torch.cuda.device_count()} here): nccl needs one GPU per rank; start at "
                "most that many ranks per machine, or train on --device cpu (gloo)"
            )
        torch.cuda.set_device(local_rank)
        comm_device = torch.device("cuda", local_rank)
    dist.init_process_group(
        backend,
        init_method=init_method,
        rank=-1 if rank is None else rank,
        world_size=-1 if world_size is None else world_size,
    )
    try:
        yield TorchReducer(comm_device)
    except BaseException:
        dist.destroy_process_group()
        raise
    # A rank that tears gloo down while its peer still talks to it can abort in gloo's
    # destructor ("terminate called without an active exception"): wait for every rank first.
    dist.barrier()
    dist.destroy_process_group()


def spawn(fn: Callable[..., T], world_size: int, *args: Any, device: str = "cpu") -> T:
    """Run `fn(*args, reducer=reducer)` on `world_size` new processes of this machine, each in the
    process group, and return rank 0's result. A failing rank stops all and re-raises here.

    A stop signal (SIGINT, SIGTERM, SIGHUP) to this process goes to every rank once (the ranks
    have their own process group, so a terminal's Ctrl-C does not reach them twice): they stop
    together at the next safe point, each with its checkpoint, and `stopping.Interrupted`
    is raised here as in a one-process run. A rank whose parent dies is sent SIGTERM.

    The ranks start with the stop signals ignored (an ignored signal stays ignored across
    exec; a blocked set does not survive `spawn`), so a Ctrl-C while they import torch does
    not reach them; a signal the parent forwards before a rank's handlers are in place is
    left in a file the rank reads once they are. A rank prints nothing on a signal
    (`stopping.quiet`), its parent speaks for the run.

    `fn` and `args` must pickle (a module-level function and plain data)."""
    logging.getLogger("torch.multiprocessing.spawn").setLevel(logging.ERROR)  # "Terminating"
    with tempfile.TemporaryDirectory(prefix="hindsight-rdzv-") as tmp:
        folder = Path(tmp)
        ranks = (world_size, folder, device, fn, args)
        # The resource tracker unblocks SIGINT and SIGTERM when it starts: start it first.
        resource_tracker.ensure_running()
        held = signal.pthread_sigmask(signal.SIG_BLOCK, stopping.SIGNALS)
        # Blocked here, a signal stays pending for the forwarding below (Linux keeps a blocked
        # signal pending even while it is ignored); ignored, it is ignored by the new ranks.
        handlers: dict[int, Any] = {s: signal.signal(s, signal.SIG_IGN) for s in stopping.SIGNALS}
        try:
            context = mp.start_processes(_spawned_rank, ranks, world_size, join=False)
        except BaseException:
            stopping.restore(handlers)
            signal.pthread_sigmask(signal.SIG_SETMASK, held)
            raise
        stopping.restore(handlers)
        forwarded: list[int] = []
        pids = [p.pid for p in context.processes]
        try:
            with _signals_forwarded(pids, forwarded, held, folder / STOP_FILE):
                while not context.join():
                    pass
        except (mp.ProcessRaisedException, mp.ProcessExitedException) as exc:
            if forwarded:  # stopped before training began: nothing was saved
                raise stopping.Interrupted(forwarded[0]) from None
            failure = _first_failure(folder, world_size, exc)
            raise failure from failure.__cause__ or exc
        if (folder / "interrupted.json").exists():
            stop = json.loads((folder / "interrupted.json").read_text())
            raise stopping.Interrupted(stop["signum"], stop["env_steps"])
        with open(folder / "result.pkl", "rb") as f:
            result: T = pickle.load(f)
    return result


@contextmanager
def _signals_forwarded(
    pids: Sequence[int], forwarded: list[int], mask: set[int | signal.Signals], note: Path
) -> Iterator[None]:
    """While the ranks run, each stop signal this process gets is written to `note` and sent
    on to every rank (and appended to `forwarded`); the signal mask `mask` is restored once
    the forwarding is in place (a signal held until then is forwarded too)."""

    def forward(signum: int, frame: object) -> None:
        if not forwarded:
            stopping.acknowledge(signum)
            note.write_text(str(signum))
        forwarded.append(signum)
        for pid in pids:
            with suppress(ProcessLookupError):
                os.kill(pid, signum)

    previous: dict[int, Any] = {s: signal.signal(s, forward) for s in stopping.SIGNALS}
    signal.pthread_sigmask(signal.SIG_SETMASK, mask)
    try:
        yield
    finally:
        stopping.restore(previous)


def _own_group_and_parent_watch() -> None:
    """A rank's signals come from its parent alone, and the parent's death stops it."""
    os.setpgrp()
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
        if os.getppid() == 1:  # the parent died before prctl
            os.kill(os.getpid(), signal.SIGTERM)


def _spawned_rank(
    rank: int,
    world_size: int,
    folder: Path,
    device: str,
    fn: Callable[..., Any],
    args: tuple[Any, ...],
) -> None:
    # Rank 0's return value goes through a file: mp.spawn returns nothing, and a pipe would
    # block on results larger than its buffer until the parent reads, which is after join.
    os.environ["LOCAL_RANK"] = str(rank)
    stopping.quiet()  # the parent acknowledges the signals it forwards
    stopping.install()  # the stop signals were ignored until here (`spawn`)
    _own_group_and_parent_watch()
    signal.pthread_sigmask(signal.SIG_UNBLOCK, stopping.SIGNALS)
    if (folder / STOP_FILE).exists():  # forwarded while this rank still ignored it
        os._exit(128 + int((folder / STOP_FILE).read_text() or signal.SIGINT))
    init = (folder / "rendezvous").resolve().as_uri()
    with process_group(device, init, rank, world_size) as reducer:
        try:
            result = fn(*args, reducer=reducer)
        except stopping.Interrupted as stop:
            # Every rank stops at the same safe point (the trainer agrees on it through the
            # reducer) with its checkpoint saved; returning, not raising, keeps the parent
            # from terminating a rank that is still writing its own.
            if rank == 0:
                record = {"signum": int(stop.signum), "env_steps": stop.env_steps}
                (folder / "interrupted.json").write_text(json.dumps(record))
            return
        except BaseException as exc:
            # When one rank fails its peers fail too, in their next collective ("connection
            # closed by peer"); the time stamp lets the parent name the rank that failed first.
            failure = {
                "time": time.time(),
                "error": f"{type(exc).__name__}: {exc}",
                "started": stopping.started(),
                "traceback": traceback.format_exc(),
            }
            (folder / f"failure{rank}.json").write_text(json.dumps(failure))
            # Leave at once. Tearing gloo down while a peer's connection is half closed, or
            # letting the interpreter's exit destroy it, can abort in C++ and print
            # "terminate called without an active exception" on the terminal all ranks share.
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(1)
    if rank == 0:
        with open(folder / "result.pkl", "wb") as f:
            pickle.dump(result, f)


class RankFailed(Exception):
    """A rank failed once training had begun, or was killed: a crash of the run (exit 1,
    with error.log), not refused input."""


class RankTraceback(Exception):
    """The traceback a failed rank recorded before it left: the cause, in error.log, of the
    failure `spawn` raises."""


def _first_failure(
    folder: Path, world_size: int, exc: mp.ProcessRaisedException | mp.ProcessExitedException
) -> Exception:
    """The failure to report: a rank killed by a signal (its peers then fail in gloo with
    "connection reset by peer", which would blame them), else the rank that failed first,
    with that rank's traceback as its `__cause__`."""
    signal_name = getattr(exc, "signal_name", None)
    if signal_name:
        return RankFailed(f"rank {exc.error_index} of {world_size} was killed by {signal_name}")
    failures = {}
    for rank in range(world_size):
        path = folder / f"failure{rank}.json"
        if path.exists():
            failures[rank] = json.loads(path.read_text())
    if not failures:  # failed before it could write
        last = exc.msg.strip().splitlines()[-1]
        return RankFailed(f"rank {exc.error_index} of {world_size} failed: {last}")
    rank = min(failures, key=lambda r: failures[r]["time"])
    line = f"rank {rank} of {world_size} failed: {failures[rank]['error']}"
    error = RankFailed(line) if failures[rank].get("started") else RuntimeError(line)
    error.__cause__ = RankTraceback(f"rank {rank}:\n{failures[rank]['traceback']}")
    return error


def _to_cpu(value: Any) -> Any:
    if isinstance(value, torch.Tensor):
        return value.detach().cpu()
    if isinstance(value, dict):
        return {k: _to_cpu(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return type(value)(_to_cpu(v) for v in value)
    return value


def launch(fn: Callable[..., Run], config: TrainConfig) -> Run | None:
    """Run `fn(config, reducer=...)` the way this process was started: as one rank of a
    torchrun launch, as `config.workers` spawned ranks, or alone. Returns rank 0's result
    (None on the other torchrun ranks, which leave reporting to rank 0)."""
    if launched_by_torchrun():
        world = int(os.environ["WORLD_SIZE"])
        if os.environ["RANK"] != "0":
            stopping.quiet()  # rank 0 speaks for the run
        if config.workers not in (1, world) and os.environ["RANK"] == "0":
            # A note, not an error: a resumed run brings the workers of its saved config.
            print(
                f"hindsight: note: torchrun starts {world} ranks (--nproc-per-node x --nnodes);"
                f" workers = {config.workers} is ignored",
                file=sys.stderr,
            )
        config = replace(config, {"workers": world})
        with process_group(config.device) as reducer:
            result = fn(config, reducer=reducer)
            rank = reducer.rank
        if rank != 0:
            return None
    elif config.workers > 1:
        result = spawn(fn, config.workers, config, device=config.device)
    else:
        return fn(config, reducer=LocalReducer())
    steps = result.env_steps
    print(f"env steps: {steps // config.workers} per rank, {steps} in total", flush=True)
    return result

"""Per-rank checkpoints: what a rank other than 0 saves beside rank 0's, and what it resumes
from.

Ranks share one set of weights but not their data: each holds its own replay storage, its
sampler's state and its own generators. So every rank K > 0 of a multi-rank run writes its
whole run payload to `OUT/ranks/rank_K/`, laid out as rank 0's files are in OUT:

    OUT/checkpoint.pt                               rank 0 (as in a single-process run)
    OUT/checkpoints/epoch_0004.pt                   rank 0's numbered copies
    OUT/ranks/rank_K/checkpoint.pt                  rank K's latest
    OUT/ranks/rank_K/checkpoints/epoch_0004.pt      rank K's numbered copies

The whole payload, weights included, because a learner's state can hold rank-local parts
(noisy nets keep the noise each rank drew). On resume rank K takes its own file back only if
it continues rank 0's checkpoint: the same world size, rank, config and counters. Otherwise
it resumes from rank 0's weights and counters alone, with fresh streams and an empty storage,
and a line says so: a rank either continues exactly or is told that it does not.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from hindsight.runio.checkpoint import CHECKPOINT_NAME, CheckpointError, load_checkpoint

RANKS_DIR = "ranks"
SHARED_COUNTERS = ("epoch", "cycle", "env_steps", "updates")
"""Counters every rank holds alike at a save; a rank file that differs here is another moment's."""
FALLBACK = "from rank 0's weights alone, with fresh streams and an empty replay storage"


def rank_home(out: str | Path, rank: int) -> Path:
    """The folder that holds `rank`'s checkpoint.pt and checkpoints/: OUT itself for rank 0."""
    return Path(out) if rank == 0 else Path(out) / RANKS_DIR / f"rank_{rank}"


def saved_world_size(data: dict[str, Any]) -> int:
    """The number of ranks that saved `data`. Single-process checkpoints name none, nor do
    those written before per-rank files: their config's `workers` says it."""
    workers = data.get("config", {}).get("workers", 1)
    return int(data.get("rank", {}).get("world_size", workers))


def mismatch(main: dict[str, Any], own: dict[str, Any], rank: int) -> str:
    """Why rank `rank`'s file `own` does not continue rank 0's checkpoint `main` ('' if it
    does): files written by one save hold the same config and the same shared counters."""
    where, saved = own.get("rank", {}), saved_world_size(main)
    if where.get("rank") != rank:
        return f"it holds the state of rank {where.get('rank')}"
    if where.get("world_size") != saved:
        return f"it was saved by {where.get('world_size')} ranks, checkpoint.pt by {saved}"
    a, b = main["counters"], own["counters"]
    if any(a[k] != b[k] for k in SHARED_COUNTERS):
        return f"it is from {_moment(b)}, checkpoint.pt from {_moment(a)}"
    if own["config"] != main["config"]:
        return "it was saved with another config than checkpoint.pt (another run)"
    return ""


def _moment(counters: dict[str, Any]) -> str:
    cycle = f" cycle {counters['cycle']}," if counters["cycle"] else ""
    return f"epoch {counters['epoch']},{cycle} {counters['env_steps']} env steps"


def own_state(out: Path, main: dict[str, Any], rank: int) -> tuple[dict[str, Any] | None, str]:
    """(rank `rank`'s own saved state, '') if it continues `main`; else (None, why not)."""
    path = rank_home(out, rank) / CHECKPOINT_NAME
    if not path.exists():
        return None, f"{path} does not exist"
    try:
        own = load_checkpoint(path)
    except CheckpointError as exc:  # its message names the file
        return None, " ".join(str(exc).split())
    why = mismatch(main, own, rank)
    return (None, f"{path} does not fit: {why}") if why else (own, "")


def resume_state(out: Path, main: dict[str, Any], rank: int, world_size: int) -> dict[str, Any]:
    """What rank `rank` of `world_size` resumes from, given rank 0's checkpoint `main`: rank
    0 takes `main`; rank K its own file if that continues `main`, else `main`'s weights and
    counters alone. A different world size is reported once, by rank 0; a missing or stale
    file by the rank it belongs to."""
    saved = saved_world_size(main)
    if saved != world_size:
        if rank == 0:
            note(world_change(saved, world_size))
        return main if rank == 0 else weights_only(main)
    if rank == 0:
        return main
    own, why = own_state(out, main, rank)
    if own is None:
        note(f"rank {rank} resumes {FALLBACK}: {why}")
        return weights_only(main)
    return own


def world_change(saved: int, world_size: int) -> str:
    """The line for a resume by another number of ranks than saved the checkpoint."""
    why = f"checkpoint.pt was saved by {saved} rank(s), this run has {world_size}"
    if world_size == 1:
        return f"the saved state of {_others(saved)} is not used: {why}"
    verb = "resumes" if world_size == 2 else "resume"
    return f"{_others(world_size)} {verb} {FALLBACK}: {why}"


def _others(world_size: int) -> str:
    """'rank 1' or 'ranks 1-K': every rank but 0 of `world_size`."""
    return "rank 1" if world_size == 2 else f"ranks 1-{world_size - 1}"


def note(line: str) -> None:
    print(f"hindsight: note: {line}", file=sys.stderr, flush=True)


def weights_only(data: dict[str, Any]) -> dict[str, Any]:
    """A checkpoint without its generators and storage: what a rank resumes from when its own
    file is missing or does not fit (restore_run then reseeds it from the epoch)."""
    return {k: v for k, v in data.items() if k not in ("rng", "storage", "sampler")}

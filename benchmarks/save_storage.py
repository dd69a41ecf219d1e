"""What `save_storage` costs: checkpoint size and seconds per save at a few buffer fills.

A Fetch run's parts are built as `hindsight train` builds them (the env's preset), their
storage filled with synthetic full-length episodes up to each fill, and the run's checkpoint
written with and without the storage (`runio.checkpoint.save_run`, fsync included): bytes on
disk and the best of `--repeats` saves. Results go to benchmarks/results/save_storage.json.
Seconds depend on the disk and the machine's load (recorded).

    python -m benchmarks.save_storage                       # FetchPush-v4, 10k..1M
    python -m benchmarks.save_storage --preset fetch-reach --fills 10000 100000
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.common import machine, write_result


def fill(parts: Any, transitions: int, rng: np.random.Generator) -> None:
    """Storage holds `transitions` steps of random full-length episodes (the file's size
    depends only on how many; the values are never trained on)."""
    storage, info = parts.storage, parts.env_info
    T, episodes = info.horizon, transitions // info.horizon
    from hindsight.types import EpisodeBatch

    chunk = 1000
    for start in range(0, episodes, chunk):
        n = min(chunk, episodes - start)
        storage.add(
            EpisodeBatch(
                observation=rng.random((n, T + 1, info.obs_dim), np.float32),
                achieved_goal=rng.random((n, T + 1, info.goal_dim), np.float32),
                desired_goal=rng.random((n, T, info.goal_dim), np.float32),
                action=rng.random((n, T, info.action_dim), np.float32),
                success=np.zeros((n, T), np.float32),
                terminated=np.zeros((n, T), np.bool_),
                length=np.full(n, T, np.int64),
                reward=-np.ones((n, T), np.float32),
            )
        )


def time_saves(out: Path, config: Any, parts: Any, repeats: int) -> tuple[int, float]:
    """(checkpoint bytes, best seconds of `repeats` saves)."""
    from hindsight.runio.checkpoint import Counters, save_run

    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        path = save_run(out, config, parts, Counters())
        best = min(best, time.perf_counter() - start)
    return path.stat().st_size, best


def main(argv: list[str] | None = None) -> None:
    from hindsight.cli import build_parser, config_from_args
    from hindsight.training.parts import build_parts

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="fetch-push")
    parser.add_argument(
        "--fills", nargs="+", type=int, default=[10_000, 100_000, 500_000, 1_000_000]
    )
    parser.add_argument("--repeats", type=int, default=3)
    argv = sys.argv[1:] if argv is None else argv
    args = parser.parse_args(argv)
    rows = []
    tmp = Path(tempfile.mkdtemp(prefix="save_storage_"))
    try:
        for transitions in args.fills:
            for save_storage in (False, True):
                flags = ["train", "--preset", args.preset, "--out", str(tmp / "run")]
                flags += ["--torch-threads", "1", "--buffer-size", str(max(transitions, 1_000_000))]
                config = config_from_args(
                    build_parser().parse_args(flags + (["--save-storage"] if save_storage else []))
                )
                parts = build_parts(config)
                fill(parts, transitions, np.random.default_rng(0))
                size, seconds = time_saves(tmp / "run", parts.config, parts, args.repeats)
                rows.append(
                    {
                        "transitions": transitions,
                        "save_storage": save_storage,
                        "checkpoint_mb": round(size / 1e6, 2),
                        "seconds_per_save": round(seconds, 3),
                    }
                )
                print(rows[-1], flush=True)
                parts.envs.close()
                parts.eval_envs.close()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    write_result(
        f"save_storage_{args.preset}",
        {
            "command": " ".join(["python -m benchmarks.save_storage", *argv]),
            "preset": args.preset,
            "rows": rows,
            "machine": machine(1),
        },
    )


if __name__ == "__main__":
    main()

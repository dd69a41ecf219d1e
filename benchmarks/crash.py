"""Kill harness: kill -9 a training run over and over, resume after each kill, and check that
the result is that of an uninterrupted run with the same seed.

    python -m benchmarks.crash [--kills 12] [--seed 0] [--workdir runs/crash]

Kills land at random moments and, through the HINDSIGHT_CRASH_POINT test hook
(hindsight/runio/rundir.py), exactly while a checkpoint is being written, between a numbered copy
and the latest checkpoint, while progress.csv is rewritten on resume and while a row is
appended to it. Signal stops (SIGINT, SIGTERM at a random moment, SIGINT while a checkpoint
is written) must exit 130 or 143 with a checkpoint; a power cut (kill -9 just after a
checkpoint, then the last line of progress.csv torn at a random byte, as an unsynced page
would be) must lose no row. A damaged checkpoint (kill -9 just after it, then 100 bytes of
its weights flipped) must be refused on resume, naming the newest good numbered copy, from
which the run goes on after the `cp` the refusal gives. `benchmarks.crash_processes` adds
kills of the actor process (collect_mode process) and of one rank of two (--workers 2).
At the end the final checkpoint's weights, optimiser state, normaliser,
replay storage, counters and generator states must equal the uninterrupted run's, every
numbered copy must exist and equal its counterpart, progress.csv must hold every epoch
exactly once with the same figures, and no temp file may be left.
"""

from __future__ import annotations

import argparse
import csv
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import torch

from benchmarks.common import write_result

FLAGS = [
    "--env", "BitFlipping-v0", "--env-kwargs", '{"n_bits": 6}', "--algo", "dqn",
    "--seed", "7", "--num-envs", "2", "--batch-size", "64", "--progress", "lines",
    "--set", "cycles_per_epoch=5", "--set", "updates_per_cycle=5", "--set", "eval_episodes=2",
    "--set", "dqn.hidden_sizes=[32]", "--set", "save_storage=true",
    "--set", "checkpoint_every=1", "--set", "buffer_size=3000",
]  # fmt: skip
MODES = (
    "checkpoint",
    "random",
    "progress-rewrite",
    "numbered",
    "progress-append",
    "sigint",
    "sigterm",
    "sigint-checkpoint",
    "torn-row",
    "damaged",
)
SIGNAL_MODES = {"sigint": signal.SIGINT, "sigterm": signal.SIGTERM}
TIMING_COLUMNS = ("wall_seconds", "time_collect", "time_sample", "time_update", "time_eval")


def train_cmd(out: Path, total_steps: int, resume: bool) -> list[str]:
    # A run killed before its first checkpoint has nothing to resume: start it over.
    where = ["--resume", str(out)] if resume else ["--out", str(out), "--overwrite"]
    return [
        sys.executable,
        "-m",
        "hindsight",
        "train",
        *FLAGS,
        "--total-steps",
        str(total_steps),
        *where,
    ]


def run_to_end(cmd: list[str], log: Path) -> None:
    with open(log, "a") as f:
        subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT, check=True, timeout=600)


def kill_once(out: Path, total_steps: int, mode: str, rng: random.Random) -> bool:
    """Start (or resume) the run and stop it as `mode` says; True if the stop landed."""
    resume = (out / "checkpoint.pt").exists()
    if mode == "progress-rewrite" and not resume:
        mode = "checkpoint"  # progress.csv is only rewritten on resume
    marker = out.parent / f"{out.name}.marker"
    marker.unlink(missing_ok=True)
    env = dict(os.environ)
    point = {"sigint-checkpoint": "checkpoint", "torn-row": "saved", "damaged": "saved"}.get(
        mode, mode
    )
    if mode not in ("random", *SIGNAL_MODES):
        nth = 1 if mode == "progress-rewrite" else rng.randint(1, 3)
        env.update(HINDSIGHT_CRASH_POINT=f"{point}:{nth}", HINDSIGHT_CRASH_MARKER=str(marker))
        if mode == "sigint-checkpoint":
            env["HINDSIGHT_CRASH_SLEEP"] = "0.5"  # the signal lands mid-write; it goes on
    started = time.time()
    with open(out.parent / f"{out.name}.log", "a") as log:
        proc = subprocess.Popen(
            train_cmd(out, total_steps, resume), stdout=log, stderr=subprocess.STDOUT, env=env
        )
        if mode in ("random", *SIGNAL_MODES):
            # Wait until training has begun (config.json is rewritten at the start of a run),
            # then stop it at a random moment of the next couple of seconds.
            config = out / "config.json"
            while proc.poll() is None and not (
                config.exists() and config.stat().st_mtime >= started
            ):
                time.sleep(0.02)
            time.sleep(rng.uniform(0.0, 2.0))
        else:
            while proc.poll() is None and not marker.exists():
                time.sleep(0.01)
        landed = proc.poll() is None
        sent = SIGNAL_MODES.get(mode, signal.SIGINT if mode == "sigint-checkpoint" else None)
        proc.send_signal(sent or signal.SIGKILL)
        code = proc.wait(timeout=120)
    if not landed and proc.returncode != 0:
        raise RuntimeError(f"the run failed by itself (exit {proc.returncode}); see its log")
    if landed and sent is not None:
        # -N: the default handler, before start-up installed ours or after the run ended;
        # a shell reports it as 128 + N too.
        if code not in (0, 128 + sent, -sent):
            raise RuntimeError(f"{mode}: exit {code}, not {128 + sent}; see {out.name}.log")
        landed = code != 0
    if landed and mode == "torn-row":
        tear_last_row(out / "progress.csv", rng)
    if landed and mode == "damaged":
        damage_and_take_the_copy(out, total_steps, rng)
    return landed


def damage_and_take_the_copy(out: Path, total_steps: int, rng: random.Random) -> None:
    """Flip 100 bytes of the checkpoint's weights; the resume must refuse it and name the
    newest good numbered copy, which is then put in its place as the refusal says."""
    flip_bytes(out / "checkpoint.pt", rng)
    proc = subprocess.run(
        train_cmd(out, total_steps, True), capture_output=True, text=True, timeout=600
    )
    said = proc.stderr.strip()
    if proc.returncode != 2 or "is damaged" not in said or "`cp " not in said:
        raise RuntimeError(f"damaged: exit {proc.returncode}, not a refusal: {said}")
    source, target = said.split("`cp ")[1].split("`")[0].split()
    shutil.copy(source, target)


def flip_bytes(path: Path, rng: random.Random, count: int = 100) -> None:
    """`count` bytes of the largest weight tensor inverted; the file is replaced, not written
    through (it may be a hard link to a numbered copy)."""
    data = torch.load(path, map_location="cpu", weights_only=True)
    weights = [t for t in data["learner"].get("q", data["learner"]).values() if torch.is_tensor(t)]
    raw = max(weights, key=lambda t: t.numel()).numpy().tobytes()
    content = bytearray(path.read_bytes())
    start = content.find(raw[:64])
    if start < 0 or len(raw) <= count:
        raise RuntimeError(f"no weight tensor of over {count} bytes found in {path}")
    offset = start + rng.randrange(len(raw) - count)
    for i in range(offset, offset + count):
        content[i] ^= 0xFF
    path.unlink()
    path.write_bytes(bytes(content))


def tear_last_row(path: Path, rng: random.Random) -> None:
    """A power cut that kept only part of the last line (its end is always lost)."""
    data = path.read_bytes()
    start = data.rstrip(b"\r\n").rfind(b"\n") + 1
    path.write_bytes(data[: rng.randint(start + 1, len(data.rstrip(b"\r\n")))])


def compare(a: Any, b: Any, where: str = "") -> list[str]:
    """Paths at which two checkpoint payloads differ (tensors bit for bit)."""
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) != set(b):
            return [f"{where}: keys {sorted(set(a) ^ set(b))}"]
        return [d for k in a for d in compare(a[k], b[k], f"{where}.{k}")]
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        if len(a) != len(b):
            return [f"{where}: lengths {len(a)} != {len(b)}"]
        return [
            d
            for i, (x, y) in enumerate(zip(a, b, strict=True))
            for d in compare(x, y, f"{where}[{i}]")
        ]
    if torch.is_tensor(a) and torch.is_tensor(b):
        same = a.shape == b.shape and a.dtype == b.dtype and torch.equal(a, b)
        return [] if same else [where]
    return [] if a == b else [f"{where}: {a!r} != {b!r}"]


def checkpoint_state(path: Path) -> dict[str, Any]:
    data = torch.load(path, map_location="cpu", weights_only=True)
    data["counters"].pop("wall_seconds", None)
    data.pop("config", None)  # holds `out`, which differs by design
    data.pop("progress", None)  # the row's timings differ; rows are compared on their own
    data.pop("digest", None)  # covers the config and timings popped here
    return data


def progress_rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in csv.DictReader(f)]


def verify(killed: Path, whole: Path) -> dict[str, Any]:
    differences = compare(
        checkpoint_state(whole / "checkpoint.pt"),
        checkpoint_state(killed / "checkpoint.pt"),
        "checkpoint",
    )
    copies = sorted(p.name for p in (whole / "checkpoints").glob("epoch_*.pt"))
    missing = [n for n in copies if not (killed / "checkpoints" / n).exists()]
    for name in sorted(set(copies) - set(missing)):
        differences += compare(
            checkpoint_state(whole / "checkpoints" / name),
            checkpoint_state(killed / "checkpoints" / name),
            name,
        )
    rows, reference = progress_rows(killed / "progress.csv"), progress_rows(whole / "progress.csv")
    epochs = [int(r["epoch"]) for r in rows]
    return {
        "epochs": len(reference),
        "lost_rows": len({r["epoch"] for r in reference} - {r["epoch"] for r in rows}),
        "checkpoint_differences": differences,
        "missing_numbered_copies": missing,
        "every_epoch_once": epochs == list(range(1, len(reference) + 1)),
        "progress_rows_equal": rows == reference,
        "temp_files_left": sorted(str(p.relative_to(killed)) for p in killed.rglob("*.tmp")),
    }


def run_harness(
    workdir: Path,
    kills: int,
    seed: int = 0,
    total_steps: int = 1500,
    modes: tuple[str, ...] = MODES,
) -> dict[str, Any]:
    """`kills` kills of one run (modes in turn), then the checks against a whole run."""
    shutil.rmtree(workdir, ignore_errors=True)
    workdir.mkdir(parents=True)
    rng = random.Random(seed)
    start = time.perf_counter()
    whole, killed = workdir / "whole", workdir / "killed"
    run_to_end(train_cmd(whole, total_steps, False), workdir / "whole.log")
    landed: dict[str, int] = {}
    attempts = 0
    while sum(landed.values()) < kills:
        attempts += 1
        if attempts > 4 * kills:
            raise RuntimeError(f"only {sum(landed.values())} of {kills} kills landed")
        mode = modes[(attempts - 1) % len(modes)]
        if kill_once(killed, total_steps, mode, rng):
            landed[mode] = landed.get(mode, 0) + 1
        elif (killed / "progress.csv").exists() and _finished(killed, total_steps):
            raise RuntimeError(
                f"the run ended after {sum(landed.values())} kills; raise total_steps"
            )
    run_to_end(train_cmd(killed, total_steps, True), workdir / "killed.log")
    result = verify(killed, whole)
    result.update(
        kills=sum(landed.values()),
        kills_by_mode=landed,
        seconds=round(time.perf_counter() - start, 1),
    )
    result["passed"] = (
        not (
            result["checkpoint_differences"]
            or result["missing_numbered_copies"]
            or result["temp_files_left"]
        )
        and result["every_epoch_once"]
        and result["progress_rows_equal"]
    )
    return result


def _finished(out: Path, total_steps: int) -> bool:
    rows = progress_rows(out / "progress.csv")
    return bool(rows) and int(rows[-1]["env_steps"]) >= total_steps


def count(text: str) -> int:
    """An argparse type: a whole number >= 0."""
    if not text.isdigit():
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {text!r}")
    return int(text)


def main() -> None:
    from benchmarks.crash_processes import run_process_harness

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kills", type=count, default=30, help="stops in all, of every kind")
    parser.add_argument("--actor-kills", type=count, default=4, help="of them, actor kills")
    parser.add_argument("--rank-kills", type=count, default=4, help="of them, rank kills")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--total-steps", type=count, default=12000)
    parser.add_argument("--workdir", default="runs/crash")
    args = parser.parse_args()
    mix = args.kills - args.actor_kills - args.rank_kills
    if mix < 1:
        parser.error(f"--kills {args.kills} leaves no kill for the main mix: give more")
    result = run_harness(Path(args.workdir), mix, args.seed, args.total_steps)
    processes = run_process_harness(
        Path(args.workdir) / "processes", args.actor_kills, args.rank_kills, args.seed
    )
    kinds = (processes["actor"], processes["ranks"])
    result.update(
        processes=processes,
        total_kills=result["kills"] + sum(k["kills"] for k in kinds),
        total_lost_rows=result["lost_rows"] + sum(k["lost_rows"] for k in kinds),
        passed=result["passed"] and processes["passed"],
    )
    write_result("crash", result)
    if not result["passed"]:
        raise SystemExit("kill harness: the killed run differs from the uninterrupted one")


if __name__ == "__main__":
    main()

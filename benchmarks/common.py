"""Shared bits of the benchmarks: the one launcher of `hindsight train`, timing, results."""

from __future__ import annotations

import contextlib
import io
import json
import os
import platform
import shutil
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from importlib import metadata
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

if TYPE_CHECKING:
    from hindsight.config import TrainConfig

RESULTS = Path(__file__).resolve().parent / "results"


def time_per_call(fn: Callable[[], Any], calls: int, repeats: int = 5) -> float:
    """Best-of-`repeats` mean seconds per call over `calls` calls (best filters other load)."""
    fn()
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(calls):
            fn()
        best = min(best, (time.perf_counter() - start) / calls)
    return best


def write_result(name: str, figures: dict[str, Any]) -> None:
    """benchmarks/results/<name>.json, then the figures as the last printed line."""
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / f"{name}.json").write_text(json.dumps(figures, indent=2) + "\n")
    print(json.dumps(figures))


def train_command(out: Path, args: Sequence[str]) -> list[str]:
    """`python -m hindsight train --out OUT ARGS...` with this interpreter, so a benchmark
    trains with the same install it runs from."""
    return [sys.executable, "-m", "hindsight", "train", "--out", str(out), *args]


def train_config(args: Sequence[str]) -> TrainConfig:
    """The config `hindsight train` runs with these arguments: preset, flags and --set by the
    CLI's own rules (a preset's section the algo does not read is left out, as there)."""
    from hindsight.cli import build_parser, config_from_args

    return config_from_args(build_parser().parse_args(["train", *args]))


def known_train_config(args: Sequence[str]) -> TrainConfig | None:
    """`train_config`, or None (argparse's message silenced) for arguments this version
    refuses, such as a finished run's marker written by an older one."""
    try:
        with contextlib.redirect_stderr(io.StringIO()):
            return train_config(args)
    except (SystemExit, ValueError):
        return None


def start_train(out: Path, args: Sequence[str], log: Path | None = None) -> subprocess.Popen[bytes]:
    """Start one training run into a fresh `out`; its output goes to `log` (default
    OUT/train.log, whose first line is the command), or to this console when log is False."""
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    cmd = train_command(out, args)
    log = log or out / "train.log"
    handle: IO[bytes] = open(log, "wb")  # noqa: SIM115 (closed with the process)
    handle.write((" ".join(cmd) + "\n").encode())
    handle.flush()
    print(" ".join(cmd[2:]), flush=True)
    return subprocess.Popen(cmd, stdout=handle, stderr=subprocess.STDOUT)


def resume_train(run: Path, args: Sequence[str]) -> subprocess.Popen[bytes]:
    """Continue `run` from its latest checkpoint (`hindsight train --resume RUN ARGS...`); its
    output is appended to RUN/train.log after a line with the command."""
    cmd = [sys.executable, "-m", "hindsight", "train", "--resume", str(run), *args]
    handle: IO[bytes] = open(run / "train.log", "ab")  # noqa: SIM115 (closed with the process)
    handle.write((" ".join(cmd) + "\n").encode())
    handle.flush()
    print(" ".join(cmd[2:]), flush=True)
    return subprocess.Popen(cmd, stdout=handle, stderr=subprocess.STDOUT)


def run_train(out: Path, args: Sequence[str]) -> None:
    """Train into a fresh `out` and wait; a failed run raises and names its log."""
    code = start_train(out, args).wait()
    if code != 0:
        raise SystemExit(f"training failed (exit {code}); see {out / 'train.log'}")


def evaluate(out: Path, episodes: int = 100, seed: int = 12345) -> dict[str, float]:
    """`hindsight eval OUT --json`: the final policy's figures on fresh episodes."""
    cmd = [sys.executable, "-m", "hindsight", "eval", str(out), "--episodes", str(episodes)]
    proc = subprocess.run(
        [*cmd, "--seed", str(seed), "--json"], check=True, capture_output=True, text=True
    )
    figures: dict[str, float] = json.loads(proc.stdout.strip().splitlines()[-1])
    return figures


def cpu_model() -> str:
    """The CPU's model name from /proc/cpuinfo, else lscpu, else what platform knows."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        for line in out.splitlines():
            if line.startswith("Model name"):
                return line.split(":", 1)[1].strip()
    except (OSError, subprocess.CalledProcessError):
        pass
    return platform.processor() or "unknown"


MACHINE_FILE = "machine.json"
"""What a run directory keeps of the machine it trained on (`record_machine`), so that a later
summary, on this machine or another, reports that machine and not its own."""


def record_machine(run: Path, torch_threads: int, device: str = "cpu", **extra: Any) -> None:
    """Write RUN/machine.json: `machine` now (the end of training), with `extra` fields."""
    host = {**machine(torch_threads, device), **extra}
    (run / MACHINE_FILE).write_text(json.dumps(host, indent=2) + "\n")


def recorded_machine(run: Path) -> dict[str, Any] | None:
    """RUN/machine.json, or None for a run that did not record it."""
    path = run / MACHINE_FILE
    if not path.exists():
        return None
    data: dict[str, Any] = json.loads(path.read_text())
    return data


def machine(torch_threads: int, device: str = "cpu") -> dict[str, Any]:
    """What a wall-clock figure depends on: CPU model and cores, whether the CPU has native
    bf16 (a `precision = "bf16"` run falls back to fp32 without it), torch's version, the run's
    torch threads and device (a GPU's name), and the load average when this was recorded."""
    from hindsight.algos.common import cpu_has_bf16

    info: dict[str, Any] = {
        "cpu": cpu_model(),
        "cores": os.cpu_count(),
        "native_bf16": cpu_has_bf16(),
        "torch": metadata.version("torch"),
        "torch_threads": torch_threads,
        "device": device,
        "load_average_1min": round(os.getloadavg()[0], 2),
    }
    if device.startswith("cuda"):
        import torch

        info["gpu"] = torch.cuda.get_device_name(torch.device(device))
    return info

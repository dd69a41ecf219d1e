"""Memory soak: train 1M env steps on bit flipping (small net, few updates) in a subprocess
and sample its resident set size (VmRSS) as it goes. After the warm-up (the replay buffer is
full and every code path has run) RSS may grow by at most 5%.

    python -m benchmarks.soak [--steps 1000000] [--warmup 0.2] [--workdir runs/soak]

Writes benchmarks/results/soak.json (figures) and soak.csv (the samples).
"""

from __future__ import annotations

import argparse
import csv
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from benchmarks.common import RESULTS, write_result

FLAGS = [
    "--env", "BitFlipping-v0", "--env-kwargs", '{"n_bits": 8}', "--algo", "dqn",
    "--num-envs", "16", "--batch-size", "64", "--progress", "lines",
    "--set", "cycles_per_epoch=50", "--set", "updates_per_cycle=2", "--set", "eval_episodes=16",
    "--set", "dqn.hidden_sizes=[64]", "--set", "buffer_size=100000",
]  # fmt: skip
"""The buffer (100k transitions) is full long before the warm-up ends, so its pages count."""
LIMIT = 0.05


def rss_kib(pid: int) -> int | None:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        return None
    return None


def last_env_steps(progress: Path) -> int:
    try:
        lines = progress.read_text().splitlines()
    except OSError:
        return 0
    return int(lines[-1].split(",")[0]) if len(lines) > 1 and lines[-1][:1].isdigit() else 0


def soak(workdir: Path, steps: int, warmup: float, every_s: float = 1.0) -> dict[str, Any]:
    shutil.rmtree(workdir, ignore_errors=True)
    workdir.mkdir(parents=True)
    out = workdir / "run"
    cmd = [sys.executable, "-m", "hindsight", "train", *FLAGS, "--total-steps", str(steps),
           "--out", str(out)]  # fmt: skip
    samples: list[tuple[float, int, int]] = []
    start = time.perf_counter()
    with open(workdir / "train.log", "w") as log:
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)
        while proc.poll() is None:
            rss = rss_kib(proc.pid)
            if rss is not None:
                env_steps = last_env_steps(out / "progress.csv")
                samples.append((round(time.perf_counter() - start, 1), env_steps, rss))
            time.sleep(every_s)
    if proc.returncode != 0:
        raise RuntimeError(f"training failed (exit {proc.returncode}); see {workdir}/train.log")
    after = [s for s in samples if s[1] >= warmup * steps]
    if len(after) < 2:
        raise RuntimeError("too few samples after the warm-up; lower --warmup or sample more")
    base, last = after[0][2], after[-1][2]
    peak = max(s[2] for s in after)
    with open(RESULTS / "soak.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["seconds", "env_steps", "rss_kib"])
        writer.writerows(samples)
    return {
        "env_steps": last_env_steps(out / "progress.csv"),
        "seconds": round(time.perf_counter() - start, 1),
        "samples": len(samples),
        "warmup_env_steps": int(warmup * steps),
        "rss_mib_first_sample": round(samples[0][2] / 1024, 1),
        "rss_mib_after_warmup": round(base / 1024, 1),
        "rss_mib_peak_after_warmup": round(peak / 1024, 1),
        "rss_mib_final": round(last / 1024, 1),
        "growth_final_vs_warmup": round(last / base - 1.0, 4),
        "growth_peak_vs_warmup": round(peak / base - 1.0, 4),
        "limit": LIMIT,
        "passed": peak / base - 1.0 <= LIMIT,
        "command": " ".join(cmd[1:]),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1_000_000)
    parser.add_argument("--warmup", type=float, default=0.2, help="fraction of the steps")
    parser.add_argument("--workdir", default="runs/soak")
    args = parser.parse_args()
    result = soak(Path(args.workdir), args.steps, args.warmup)
    write_result("soak", result)
    if not result["passed"]:
        raise SystemExit(f"RSS grew by more than {LIMIT:.0%} after the warm-up")


if __name__ == "__main__":
    main()

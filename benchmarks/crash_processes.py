"""The kill harness's process kinds: kill -9 the actor process of a collect_mode process run,
or its learner, and one rank of a --workers 2 run; resume after each kill.

    python -m benchmarks.crash_processes [--actor-kills 5] [--rank-kills 5] [--seed 0]

Each kill lands at the HINDSIGHT_CRASH_POINT hook (the run pauses just after a checkpoint, or
between two cycles), so it is never early or late on a busy machine. After an actor kill the
learner must exit 1 naming it; after a learner kill its actor and multiprocessing's resource
tracker must end too (no orphan). After a rank kill the run must exit 1 naming that rank and
its signal, with error.log. In the end every epoch is logged exactly once (no lost row), and
the two-rank run, whose resumes are bit for bit, equals a run that was never killed.
"""

from __future__ import annotations

import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from benchmarks.crash import checkpoint_state, compare, progress_rows

ACTOR_FLAGS = [
    "--env", "BitFlipping-v0", "--env-kwargs", '{"n_bits": 6}', "--algo", "dqn", "--seed", "7",
    "--num-envs", "2", "--batch-size", "64", "--progress", "lines",
    "--set", "collect_mode=process", "--set", "cycles_per_epoch=5",
    "--set", "updates_per_cycle=5", "--set", "eval_episodes=2", "--set", "dqn.hidden_sizes=[32]",
    "--set", "checkpoint_every=1",
]  # fmt: skip
RANK_FLAGS = [
    "--env", "FetchReach-v4", "--algo", "ddpg", "--seed", "5", "--num-envs", "2",
    "--batch-size", "32", "--progress", "lines", "--workers", "2",
    "--set", "cycles_per_epoch=2", "--set", "updates_per_cycle=2", "--set", "eval_episodes=1",
    "--set", "ddpg.hidden_sizes=[16,16]", "--set", "save_storage=true",
    "--set", "checkpoint_every=1",
]  # fmt: skip


def command(flags: list[str], out: Path, total_steps: int) -> list[str]:
    where = ["--resume", str(out)] if (out / "checkpoint.pt").exists() else ["--out", str(out)]
    if where[0] == "--out":
        where.append("--overwrite")  # killed before its first checkpoint: start it over
    argv = [sys.executable, "-m", "hindsight", "train", *flags]
    return [*argv, "--total-steps", str(total_steps), *where]


def children(pid: int) -> dict[int, str]:
    """The processes whose parent is `pid`, with their command lines (from /proc)."""
    found = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            ppid = int(stat.read_text().rpartition(")")[2].split()[1])
            if ppid == pid:
                found[int(stat.parent.name)] = (stat.parent / "cmdline").read_bytes().decode()
        except (OSError, ValueError):
            continue
    return found


def running(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[0] != "Z"
    except OSError:
        return False


def paused(cmd: list[str], out: Path, point: str) -> tuple[subprocess.Popen[bytes], Path]:
    """Start `cmd` and wait until it pauses at the crash point `point` (or ends)."""
    marker = out.parent / f"{out.name}.marker"
    marker.unlink(missing_ok=True)
    env = dict(os.environ, HINDSIGHT_CRASH_POINT=point, HINDSIGHT_CRASH_MARKER=str(marker))
    env["HINDSIGHT_CRASH_SLEEP"] = "600"
    log = open(out.parent / f"{out.name}.log", "ab")  # noqa: SIM115 - the child writes it
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.PIPE, env=env)
    log.close()
    while proc.poll() is None and not marker.exists():
        time.sleep(0.01)
    return proc, marker


def wait_gone(pids: list[int], seconds: float = 120.0) -> list[int]:
    """The pids still running after up to `seconds`."""
    deadline = time.monotonic() + seconds
    while any(running(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    return [p for p in pids if running(p)]


Outcome = tuple[bool, str]
"""(whether the kill landed, '' if the run behaved or else what went wrong)."""


def kill_actor_run(out: Path, total_steps: int, rng: random.Random, learner: bool) -> Outcome:
    """One kill of the actor (or, with `learner`, of the learner) just after a checkpoint."""
    cmd = command(ACTOR_FLAGS, out, total_steps)
    proc, marker = paused(cmd, out, f"saved:{rng.randint(1, 2)}")
    if proc.poll() is not None:
        return False, "" if proc.returncode == 0 else f"failed by itself: {proc.stderr!r}"
    helpers = children(proc.pid)
    actors = [p for p, line in helpers.items() if "spawn_main" in line]
    if len(actors) != 1:
        return True, f"expected one actor process, found {helpers}"
    if learner:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        left = wait_gone(list(helpers))
        return True, f"orphans left after the learner's kill: {left}" if left else ""
    os.kill(actors[0], signal.SIGKILL)
    marker.unlink()  # the learner goes on, and finds its actor gone
    _, err = proc.communicate(timeout=600)
    said = err.decode()
    if proc.returncode != 1 or "killed by SIGKILL" not in said or said.count("\n") != 1:
        return True, f"actor kill: exit {proc.returncode}, stderr {said!r}"
    left = wait_gone(list(helpers))
    return True, f"processes left after the actor's kill: {left}" if left else ""


def kill_rank_run(out: Path, total_steps: int, rng: random.Random) -> Outcome:
    """kill -9 of a random rank of two while both pause between two cycles."""
    cmd = command(RANK_FLAGS, out, total_steps)
    proc, marker = paused(cmd, out, f"cycle:{rng.randint(1, 2)}")
    if proc.poll() is not None:
        return False, "" if proc.returncode == 0 else f"failed by itself: {proc.stderr!r}"
    ranks = sorted(p for p, line in children(proc.pid).items() if "spawn_main" in line)
    if len(ranks) != 2:
        return True, f"expected two ranks, found {ranks}"
    rank = rng.randrange(2)
    os.kill(ranks[rank], signal.SIGKILL)
    _, err = proc.communicate(timeout=600)
    marker.unlink(missing_ok=True)
    said = err.decode()
    named = "was killed by SIGKILL" in said and (out / "error.log").exists()
    if proc.returncode != 1 or not named or said.count("\n") != 1:
        return True, f"rank kill: exit {proc.returncode}, stderr {said!r}"
    return True, ""


def finish(flags: list[str], out: Path, total_steps: int) -> None:
    subprocess.run(command(flags, out, total_steps), check=True, timeout=1200,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip


def epochs_once(out: Path) -> bool:
    epochs = [int(r["epoch"]) for r in progress_rows(out / "progress.csv")]
    return epochs == list(range(1, len(epochs) + 1))


def gaps(out: Path) -> int:
    """Epochs missing below the last one logged (rows lost on the way)."""
    epochs = {int(r["epoch"]) for r in progress_rows(out / "progress.csv")}
    return max(epochs, default=0) - len(epochs)


def landed_kills(kills: int, kill: Any) -> tuple[int, list[str]]:
    """Call `kill(i)` until `kills` kills landed, or the run ended before one did."""
    landed, problems = 0, []
    while landed < kills:
        hit, problem = kill(landed)
        landed += hit
        problems += [problem] if problem else []
        if not hit and not problem:
            problems.append(f"the run ended after {landed} of {kills} kills: raise total_steps")
            break
    return landed, problems


def run_actor_harness(workdir: Path, kills: int, rng: random.Random, total_steps: int) -> dict:
    out = workdir / "actor"
    landed, problems = landed_kills(
        kills, lambda i: kill_actor_run(out, total_steps, rng, learner=i % 2 == 1)
    )
    finish(ACTOR_FLAGS, out, total_steps)
    rows = progress_rows(out / "progress.csv")
    done = bool(rows) and int(rows[-1]["env_steps"]) >= total_steps
    return {
        "kills": landed,
        "problems": problems,
        "lost_rows": gaps(out),
        "every_epoch_once": epochs_once(out) and done,
    }


def run_rank_harness(workdir: Path, kills: int, rng: random.Random, total_steps: int) -> dict:
    whole, out = workdir / "ranks_whole", workdir / "ranks"
    finish(RANK_FLAGS, whole, total_steps)
    landed, problems = landed_kills(kills, lambda i: kill_rank_run(out, total_steps, rng))
    finish(RANK_FLAGS, out, total_steps)
    differences = []
    for path in ("checkpoint.pt", "ranks/rank_1/checkpoint.pt"):
        differences += compare(checkpoint_state(whole / path), checkpoint_state(out / path), path)
    rows, reference = progress_rows(out / "progress.csv"), progress_rows(whole / "progress.csv")
    return {
        "kills": landed,
        "problems": problems,
        "lost_rows": len({r["epoch"] for r in reference} - {r["epoch"] for r in rows}),
        "every_epoch_once": epochs_once(out),
        "progress_rows_equal": rows == reference,
        "checkpoint_differences": differences,
    }


def run_process_harness(
    workdir: Path, actor_kills: int, rank_kills: int, seed: int = 0
) -> dict[str, Any]:
    shutil.rmtree(workdir, ignore_errors=True)
    workdir.mkdir(parents=True)
    rng = random.Random(seed)
    start = time.perf_counter()
    actor = run_actor_harness(workdir, actor_kills, rng, total_steps=900)
    ranks = run_rank_harness(workdir, rank_kills, rng, total_steps=4000)
    passed = actor["kills"] == actor_kills and ranks["kills"] == rank_kills
    passed = passed and not actor["problems"] and not actor["lost_rows"]
    passed = passed and actor["every_epoch_once"]
    passed = passed and not ranks["problems"] and not ranks["lost_rows"]
    passed = passed and ranks["progress_rows_equal"] and not ranks["checkpoint_differences"]
    return {
        "actor": actor,
        "ranks": ranks,
        "seconds": round(time.perf_counter() - start, 1),
        "passed": passed,
    }

"""Exit statuses that tell bad input from a crash, each with one line on stderr.

0    done
1    a runtime failure (an env that raised mid-run, a bug, a full disk, no memory): one
     line naming the cause and the file that holds the full traceback (RUN/error.log,
     or a file in the temp folder when there is no run directory to write to)
2    input refused before training started (flags, config, env, checkpoint, --out, lock)
3    a non-finite number stopped the run (guards.NonFiniteError)
128+N  a signal stopped the command: 130 SIGINT, 143 SIGTERM, 129 SIGHUP
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
import traceback
from pathlib import Path

from hindsight.config.checks import ConfigError
from hindsight.runio import stopping
from hindsight.runio.guards import NonFiniteError

CRASHED = 1
BAD_INPUT = 2
STOPPED = 3


def report(exc: BaseException, run_dir: Path | None, started: bool) -> int:
    """Print one line for `exc` and return the exit status. `started`: training had begun
    (then a ValueError or RuntimeError is a failure of the run, not refused input)."""
    if isinstance(exc, stopping.Interrupted):
        return _interrupted(exc, run_dir)
    if isinstance(exc, NonFiniteError):
        return fail(exc, STOPPED)
    if isinstance(exc, ConfigError) or _refused_input(exc, started):
        if isinstance(exc, OSError) and not isinstance(exc, ConfigError):
            where = f" {exc.filename}" if exc.filename else ""
            reason = f"{exc.strerror or exc}"
            return fail(f"cannot use{where}: {reason}; check the path and its permissions", 2)
        return fail(exc, BAD_INPUT)
    log = write_traceback(exc, run_dir)
    saved = f"full traceback in {log}" if log else "no traceback file could be written"
    return fail(f"{_cause(exc, started)} ({saved})", CRASHED)


def _refused_input(exc: BaseException, started: bool) -> bool:
    if started:
        return False
    from hindsight.runio.checkpoint import CheckpointError

    if isinstance(exc, CheckpointError):
        return True
    gym_error = sys.modules.get("gymnasium.error")
    if gym_error is not None and isinstance(exc, gym_error.Error):
        return True
    full = isinstance(exc, OSError) and exc.errno == 28
    return isinstance(exc, (ValueError, RuntimeError, OSError)) and not full


def _cause(exc: BaseException, started: bool) -> str:
    from hindsight.runio.rundir import DiskFullError

    if isinstance(exc, DiskFullError):
        return exc.strerror or str(exc)
    if isinstance(exc, MemoryError):
        return "out of memory: lower --set buffer_size, --batch-size or --num-envs"
    text = " ".join(str(exc).split())[:300]
    what = f"{type(exc).__name__}{': ' + text if text else ''}"
    when = "crashed while training" if started else "crashed"
    return f"{when}: {what}"


def _interrupted(exc: stopping.Interrupted, run_dir: Path | None) -> int:
    name = exc.args[0] if exc.args else "a signal"
    if exc.env_steps is not None and run_dir is not None:
        print(
            f"hindsight: interrupted ({name}) at step {exc.env_steps}; checkpoint saved; "
            f"resume with: hindsight train --resume {run_dir}",
            file=sys.stderr,
        )
    else:
        print(f"hindsight: interrupted ({name}); nothing was left half-written", file=sys.stderr)
    return exc.status


def fail(problem: object, status: int) -> int:
    """One line on stderr, whatever the message held (env errors may span lines)."""
    print(f"hindsight: error: {' '.join(str(problem).split())}", file=sys.stderr)
    return status


def write_traceback(exc: BaseException, run_dir: Path | None) -> Path | None:
    """The full traceback, appended to RUN/error.log (or a temp file); its path."""
    text = "".join(traceback.format_exception(exc))
    stamp = time.strftime("%Y-%m-%d %H:%M:%S")
    header = f"--- {stamp} pid {os.getpid()}: {' '.join(sys.argv)}\n"
    candidates = []
    if run_dir is not None and run_dir.is_dir():
        candidates.append(run_dir / "error.log")
    candidates.append(Path(tempfile.gettempdir()) / f"hindsight-error-{os.getpid()}.log")
    for path in candidates:
        try:
            with open(path, "a") as f:
                f.write(header + text)
            return path
        except OSError:
            continue
    return None

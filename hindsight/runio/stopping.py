"""Clean stops on SIGINT, SIGTERM and SIGHUP.

Before training starts (and in `eval`, `plot`, `video`) a signal raises `Interrupted` at
once. While a run trains, the first signal only asks it to stop, and one line says so at
once: the trainer finishes its cycle, writes the checkpoint and raises `Interrupted` with the
env step it stopped at. A second SIGINT (or SIGTERM, SIGHUP) while it does so exits at once,
without a traceback; the previous checkpoint stands, as after a kill. Ranks and the actor
process are `quiet`: their parent speaks for the run.

A stop is honoured within a bounded time: a cycle too long to finish (a thousand envs, say)
checks `exit_if_overdue` between its env steps, episodes and updates, and once the stop was
asked `grace_seconds()` ago (30 s; HINDSIGHT_STOP_GRACE_S) it exits there, as a second
signal would: the cycle's work is dropped and the last checkpoint stands.

The exit status is 128 + the signal number, as shells report: 130, 143, 129.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from types import FrameType
from typing import Any

SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
_state: dict[str, int | None] = {"requested": None}
_hint = [""]
_asked_at = [0.0]
_quiet = threading.Event()
_deferred = threading.Event()
_started = threading.Event()


class Interrupted(Exception):
    """A signal stopped the command; `env_steps` is set when training stopped cleanly."""

    def __init__(self, signum: int, env_steps: int | None = None) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum
        self.env_steps = env_steps

    @property
    def status(self) -> int:
        return 128 + self.signum


def install() -> dict[int, Any]:
    """Handle the stop signals in this process (main thread only; elsewhere a no-op);
    returns the handlers replaced, for `restore`."""
    if threading.current_thread() is not threading.main_thread():
        return {}
    return {signum: signal.signal(signum, _handle) for signum in SIGNALS}


def quiet(on: bool = True) -> None:
    """While on, a signal prints nothing here: a rank or an actor process, whose parent
    speaks for the run."""
    if on:
        _quiet.set()
    else:
        _quiet.clear()


def restore(previous: dict[int, Any]) -> None:
    for signum, handler in previous.items():
        signal.signal(signum, handler)


def defer(on: bool = True) -> None:
    """While on, a first signal is recorded for `requested()` instead of raised. Turning
    it on marks training as started (`started()`)."""
    if on:
        _deferred.set()
        _started.set()
    else:
        _deferred.clear()


def started() -> bool:
    """Whether a run began training in this process since `reset()`."""
    return _started.is_set()


def set_hint(text: str) -> None:
    """What the line printed on a second signal tells the user to do next."""
    _hint[0] = text


def requested() -> int | None:
    """The signal that asked the run to stop, or None."""
    return _state["requested"]


def reset() -> None:
    _state["requested"] = None
    _hint[0] = ""
    _deferred.clear()
    _started.clear()


def _handle(signum: int, frame: FrameType | None) -> None:
    if not _deferred.is_set():
        if _quiet.is_set():  # a rank outside training: its parent reports the stop
            os._exit(128 + signum)
        raise Interrupted(signum)
    name = signal.Signals(signum).name
    if _state["requested"] is None:
        _state["requested"] = signum
        _asked_at[0] = time.monotonic()
        acknowledge(signum)
        return
    hint = f"; {_hint[0]}" if _hint[0] else ""
    _say(f"hindsight: {name} again: stopped at once; the last checkpoint stands{hint}")
    os._exit(128 + signum)


def grace_seconds() -> float:
    """How long a stop waits for the next safe point before `exit_if_overdue` exits."""
    return float(os.environ.get("HINDSIGHT_STOP_GRACE_S", "30"))


def exit_if_overdue() -> None:
    """Between two steps of a long cycle: exit at once if a stop was asked over
    `grace_seconds()` ago (no safe point came since), keeping the last checkpoint."""
    signum = _state["requested"]
    if signum is None or time.monotonic() - _asked_at[0] < grace_seconds():
        return
    name = signal.Signals(signum).name
    hint = f"; {_hint[0]}" if _hint[0] else ""
    _say(
        f"hindsight: {name}: the cycle under way is too long to finish; stopped at once; the "
        f"last checkpoint stands{hint}"
    )
    os._exit(128 + signum)


def acknowledge(signum: int) -> None:
    """The line a first signal prints at once: the stop is under way."""
    name = signal.Signals(signum).name
    _say(
        f"hindsight: {name} received: stopping at the next safe point; send it again to stop "
        "at once"
    )


def _say(line: str) -> None:
    if not _quiet.is_set():
        sys.stderr.write(line + "\n")
        sys.stderr.flush()

"""`python -m hindsight` and the `hindsight` command.

The stop signals are handled before anything heavy is imported (torch, gymnasium and the
trainer take seconds on a busy machine): Ctrl-C during start-up is one line and exit 130."""

from __future__ import annotations

import signal
import sys

from hindsight.runio import stopping
from hindsight.runio.crashpoint import crash_point


def main() -> int:
    stopping.install()
    try:
        crash_point("startup")  # a test lands its signal here, before the imports
        from hindsight.cli import main as run

        return run()
    except stopping.Interrupted as stop:
        stopping.restore({s: signal.SIG_IGN for s in stopping.SIGNALS})
        sys.stderr.write(f"hindsight: interrupted ({stop}); nothing was left half-written\n")
        return stop.status


if __name__ == "__main__":
    raise SystemExit(main())

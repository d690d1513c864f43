"""What every command module shares, below the command layer: stage messages, the one-line
refusal (exit 2) and loading a design file. Only the standard library at import time.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

from cppr_fab.app.exits import EXIT_BAD_INPUT
from cppr_fab.app.signals import raise_swallowed


#: ``CPPR_FAB_PROGRESS=1`` shows progress on stderr also when it is not a terminal (scripts and
#: tests that wait for a stage through a pipe); ``0`` hides it on a terminal too (docs/commands.md)
PROGRESS_ENV = "CPPR_FAB_PROGRESS"


def progress_shown(quiet: bool) -> bool:
    """Whether a long command shows progress: never with -q/--json; else when stderr is a
    terminal, unless :data:`PROGRESS_ENV` says 1 (always) or 0 (never)."""
    if quiet:
        return False
    wanted = os.environ.get(PROGRESS_ENV, "").strip()
    if wanted in ("0", "1"):
        return wanted == "1"
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):  # a replaced or closed stderr
        return False


class Progress:
    """Progress of a long command on stderr (:func:`progress_shown`): numbered stages
    (``[k/n] message``, each call one stage) or a running count (:meth:`count`)."""

    def __init__(self, quiet: bool, total: int):
        self.show, self.total, self.k = progress_shown(quiet), total, 0
        self.t0, self._open = time.monotonic(), False

    def __call__(self, message: str) -> None:
        raise_swallowed()  # an interrupt Python swallowed ends the command here, at a stage's start
        self.k += 1
        if self.show:
            print(f"[{self.k}/{self.total}] {message}", file=sys.stderr, flush=True)

    def count(self, n: int, what: str) -> None:
        """``n`` more of ``total`` items done: one line redrawn in place on a terminal, a line each
        through a pipe."""
        self.k += n
        if not self.show:
            return
        rate = self.k / max(time.monotonic() - self.t0, 1e-9)
        line = f"{self.k}/{self.total} {what} ({rate:.1f}/s)"
        if sys.stderr.isatty():
            print(f"\r{line}", end="", file=sys.stderr, flush=True)
            self._open = True
        else:
            print(line, file=sys.stderr, flush=True)

    def close(self) -> None:
        """Ends a count's line redrawn in place."""
        if self._open:
            print(file=sys.stderr, flush=True)
            self._open = False


def fail(message: str) -> int:
    print(f"cppr-fab: {message}", file=sys.stderr)
    return EXIT_BAD_INPUT


def load_robot_file(path: Path):
    """The robot a design file describes (a single-segment file: a robot of one segment)."""
    from cppr_fab.app.robot_file import load_robot

    if not path.exists():  # a FIFO, device or directory: refused by name when it is opened
        raise FileNotFoundError(f"no such design file: {path}")
    return load_robot(path)


def load(path: Path):
    """A single-segment design (a one-segment ``segments`` file is the same design); DesignError
    for a multi-segment file, which this command does not take."""
    from cppr_fab.model.errors import DesignError, Problem

    robot = load_robot_file(path)
    if robot.m > 1:
        raise DesignError(Problem("segments", f"this command takes one tube pair; the file has {robot.m} "
                                  "(multi-segment designs: simulate --joints, ik, check, build)"))
    return robot.segments[0].design

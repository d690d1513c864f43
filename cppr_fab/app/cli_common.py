"""What every command module shares, below the command layer: stage messages, the one-line
refusal (exit 2) and loading a design file. Only the standard library at import time.
"""

from __future__ import annotations

import sys
from pathlib import Path

from cppr_fab.app.exits import EXIT_BAD_INPUT


class Progress:
    """Stage messages on stderr for long commands; silent with -q."""

    def __init__(self, quiet: bool, total: int):
        self.quiet, self.total, self.k = quiet, total, 0

    def __call__(self, message: str) -> None:
        self.k += 1
        if not self.quiet:
            print(f"[{self.k}/{self.total}] {message}", file=sys.stderr, flush=True)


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

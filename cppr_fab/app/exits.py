"""The command line's exit statuses, and the handling that makes every ending one of them.

0 success; 1 a check failed (the files are still written); 2 bad input, an infeasible design or
an output that could not be written (the path named; nothing written, an earlier DIR/<name>
unchanged); 3 everything was written but standard output could not be (a full disk; a reader
that closed the pipe, as ``| head`` does, is not an error); 130 interrupted (Ctrl-C) and 143
terminated (SIGTERM), after one line saying whether DIR/<name> changed. None prints a traceback.

How the signals reach the command: :mod:`cppr_fab.app.signals`. Whether DIR/<name> changed is
read from the file system when the line is printed, not from what the command believes it did,
so the line is true wherever the signal landed.
"""

from __future__ import annotations

import os
import sys
from typing import TYPE_CHECKING

from cppr_fab.app.signals import INTERRUPTS, Terminated, exit_status, handled, interrupted, settled

if TYPE_CHECKING:
    from collections.abc import Callable
    from pathlib import Path

__all__ = ["Terminated", "outcome", "snapshot"]

EXIT_OK, EXIT_CHECK_FAILED, EXIT_BAD_INPUT, EXIT_STDOUT_LOST = 0, 1, 2, 3
EXIT_INTERRUPTED, EXIT_TERMINATED = 130, 143  # 128 + SIGINT, 128 + SIGTERM, as shells report them


class _GuardedStdout:
    """Standard output that records its first write error instead of raising it mid-command.

    The files a command writes are its result; the lines on stdout only tell about them, so a
    full disk behind ``> file`` must not turn a finished build into a failure (see :func:`outcome`).
    """

    def __init__(self, stream):
        self.stream, self.lost = stream, None

    def write(self, text: str) -> int:
        if self.lost is None:
            try:
                return self.stream.write(text)
            except OSError as e:
                self.lost = e
        return len(text)

    def flush(self) -> None:
        if self.lost is None:
            try:
                self.stream.flush()
            except OSError as e:
                self.lost = e

    def __getattr__(self, name):
        return getattr(self.stream, name)


def snapshot(path: Path):
    """Which file or folder is at ``path`` now (device and inode), or None.

    Every output is replaced, never changed in place (a new folder swapped in, a file renamed
    over the old one), and the new one is made while the old one still exists, so a changed
    output has another inode."""
    try:
        st = os.lstat(path)
    except OSError:
        return None
    return st.st_dev, st.st_ino


def interrupted_line(args) -> str:
    """What an interrupt leaves, in words: nothing written, DIR/<name> unchanged, or written."""
    target = getattr(args, "target", None)
    if target is None:
        return "interrupted; nothing written"
    if snapshot(target) == getattr(args, "before", None):
        return f"interrupted; {target} unchanged"
    return f"interrupted after {target} was written"


def outcome(args, command: Callable[[object], int]) -> int:
    """``command(args)``'s exit status, with interrupts, SIGTERM and a lost stdout turned into theirs.

    A command that writes DIR/<name> sets ``args.target`` (and ``args.before``, its :func:`snapshot`)
    so the interrupt line can say whether it changed.
    """
    stdout, sys.stdout = sys.stdout, _GuardedStdout(sys.stdout)
    try:
        with handled():
            try:
                code = command(args)
                settled()  # a signal from here on is dropped: the result stands as reported
                if interrupted() is not None:  # one the command caught in another form
                    raise interrupted()
            except BaseException as e:
                e = e if isinstance(e, INTERRUPTS) else interrupted()
                if e is None:
                    raise
                print(f"cppr-fab: {interrupted_line(args)}", file=sys.stderr)
                code = exit_status(e)
    finally:
        sys.stdout.flush()
        guarded, sys.stdout = sys.stdout, stdout
    lost = guarded.lost
    if lost is not None and not isinstance(lost, BrokenPipeError):  # a closed pipe (| head) is the reader's choice
        wrote = code in (EXIT_OK, EXIT_CHECK_FAILED) and getattr(args, "target", None) is not None
        print(f"cppr-fab: could not write to standard output: {lost.strerror or lost}"
              + (f" ({args.target} was written)" if wrote else ""), file=sys.stderr)
        code = EXIT_STDOUT_LOST if code in (EXIT_OK, EXIT_CHECK_FAILED) else code
    return code

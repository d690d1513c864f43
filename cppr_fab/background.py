"""Render the report figures in a forked child process while the build makes meshes and files.

Matplotlib's import and the five figures are the longest part of a build (about 1 s of 1.8 s on
the 2-core reference machine); meshes, print and laser files are independent of them, so a child
forked right after the design is resolved renders them on the other core. The child sends the PNG
bytes back through a pipe and leaves with ``os._exit``. Off Linux (where forking a process with
system frameworks loaded is unsafe), or when the child fails, the figures are rendered in this
process instead: the bytes are the same either way.
"""

from __future__ import annotations

import os
import pickle
import signal
import sys

from .design import Resolved


class Figures:
    """The report figures of ``resolved``: started now, collected by :meth:`result`."""

    def __init__(self, resolved: Resolved):
        self.resolved = resolved
        self.pid: int | None = None
        self.fd: int | None = None
        # Linux only: forking a process that has loaded macOS system frameworks is not safe
        if not (hasattr(os, "fork") and sys.platform.startswith("linux")):
            return
        r, w = os.pipe()
        pid = os.fork()
        if pid == 0:  # child: render, send, leave without running the parent's exit handlers
            code = 1
            try:
                os.close(r)
                from .plots import all_figures

                with os.fdopen(w, "wb") as f:
                    f.write(pickle.dumps(all_figures(resolved)))
                code = 0
            finally:
                os._exit(code)
        os.close(w)
        self.pid, self.fd = pid, r

    def result(self) -> dict[str, bytes]:
        """Figure name → PNG bytes (waits for the child)."""
        if self.pid is not None:
            with os.fdopen(self.fd, "rb") as f:
                data = f.read()
            self.fd = None
            _, status = os.waitpid(self.pid, 0)
            self.pid = None
            if status == 0 and data:
                return pickle.loads(data)
        from .plots import all_figures

        return all_figures(self.resolved)

    def cancel(self) -> None:
        """Stop the child (a build that fails before its report)."""
        if self.pid is not None:
            try:
                os.kill(self.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            os.waitpid(self.pid, 0)
            self.pid = None
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None

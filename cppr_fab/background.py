"""Render the report figures in forked worker processes while the build makes meshes and files.

Matplotlib's import (about 0.3 s) and the five figures (about 0.65 s) would be most of a build's
time, and the meshes, print and laser files do not depend on them. So ``cppr-fab build`` starts a
worker before it has even read the design file:

    this process:  read design ─ send ─ import, design, meshes, print and laser files, checks … collect → report.md
    worker 1:      import matplotlib ── receive, design, sweep ─ fork ─ render group 1 ─┐
    worker 2:                                                     └─ render group 2 ─┴→ PNGs by pipe

:meth:`Figures.send` hands the workers the loaded :class:`~cppr_fab.model.Design` (a few kB
through a pipe; they design the robot themselves, which is deterministic and takes milliseconds).
Each worker renders its share of :data:`GROUPS` and sends the PNG bytes back through its own pipe.
:meth:`Figures.cancel` asks worker 1 to stop, and it kills and reaps worker 2 before it goes (so no
orphan is left for an init that may not reap it); if it does not answer, the whole process group
is killed. Whatever the workers do
not deliver (one failed, the design was never sent, or this is not Linux, where forking a process
with system frameworks loaded is unsafe) is rendered in this process instead: the bytes are the
same either way. Workers never print: a failure shows only as figures rendered here.

Only the standard library is imported here, so the fork happens before any heavy import.
"""

from __future__ import annotations

import gc
import os
import pickle
import signal
import sys
import time
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .design import Resolved
    from .model import Design

#: The figures each worker renders: about equal render times (0.35 s and 0.33 s for the radial
#: S-curve template on the 2-core reference machine, 0.30 s and 0.31 s for Table I).
GROUPS: tuple[tuple[str, ...], ...] = (
    ("fig_workspace.png", "fig_sections.png"),
    ("fig_shapes.png", "fig_strain.png", "fig_pattern.png"),
)
# Room in the design pipe, so that sending never waits for a worker still importing matplotlib
# (a 500-notch table pickles to 28 kB, within even the default 64 kB; Linux allows up to 1 MiB).
_PIPE_BYTES = 1 << 20
# How long cancel() waits for worker 1 to stop its children and itself, in 10 ms polls.
_STOP_POLLS = 200


def _can_fork() -> bool:
    return hasattr(os, "fork") and sys.platform.startswith("linux")


class Figures:
    """The report figures of one design: workers start at construction, :meth:`send` gives them
    the design, :meth:`result` collects the PNGs."""

    def __init__(self, groups: tuple[tuple[str, ...], ...] = GROUPS):
        self.groups = groups
        self.pid: int | None = None
        self.fds: list[int] = []
        self.send_fd: int | None = None
        if not _can_fork():
            return
        design_r, design_w = os.pipe()
        pipes = [os.pipe() for _ in groups]
        pid = os.fork()
        if pid == 0:
            os.close(design_w)
            _worker(design_r, groups, pipes)  # never returns
        os.close(design_r)
        for _, w in pipes:
            os.close(w)
        try:
            os.setpgid(pid, pid)  # also done by the worker: whichever runs first makes the group
        except OSError:
            pass
        self.pid, self.fds, self.send_fd = pid, [r for r, _ in pipes], design_w

    def send(self, design: Design) -> None:
        """Give the workers the design to draw (never blocks; if the design does not fit the pipe,
        the workers get nothing and :meth:`result` renders everything here)."""
        if self.send_fd is None:
            return
        import fcntl  # Linux only, like the workers

        fd, self.send_fd = self.send_fd, None
        try:
            data = pickle.dumps(design)
            try:
                fcntl.fcntl(fd, fcntl.F_SETPIPE_SZ, _PIPE_BYTES)
            except (AttributeError, OSError):  # an older kernel or a lower limit: 64 kB it is
                pass
            os.set_blocking(fd, False)
            os.write(fd, data)  # all of it, or the worker cannot unpickle a part and gives up
        except Exception:  # noqa: BLE001 - any failure here only means the figures are drawn here
            pass
        finally:
            os.close(fd)

    def result(self, resolved: Resolved) -> dict[str, bytes]:
        """Figure name → PNG bytes for every figure in the report's order (waits for the workers).

        ``resolved`` is this process's design of the same robot, used for whatever the workers did
        not deliver.
        """
        from .plots import FIGURES, render

        self._close_send()
        got: dict[str, bytes] = {}
        for fd, names in zip(self.fds, self.groups):
            with os.fdopen(fd, "rb") as f:
                data = f.read()
            try:
                part = pickle.loads(data) if data else None
            except Exception:  # a worker killed mid-write: render its share here
                part = None
            if isinstance(part, dict) and list(part) == list(names):
                got.update(part)
        self.fds = []
        if self.pid is not None:
            os.waitpid(self.pid, 0)
            self.pid = None
        missing = [n for n in FIGURES if n not in got]
        if missing:
            got.update(render(resolved, missing))
        return {n: got[n] for n in FIGURES}

    def cancel(self) -> None:
        """Stop the workers (a build that fails before its report); harmless after :meth:`result`."""
        self._close_send()
        if self.pid is not None:
            try:
                os.kill(self.pid, signal.SIGTERM)
            except OSError:
                pass
            for _ in range(_STOP_POLLS):
                if os.waitpid(self.pid, os.WNOHANG)[0]:
                    break
                time.sleep(0.01)
            else:  # not answering: end the whole group
                try:
                    os.killpg(self.pid, signal.SIGKILL)
                except OSError:
                    pass
                os.waitpid(self.pid, 0)
            self.pid = None
        for fd in self.fds:
            os.close(fd)
        self.fds = []

    def _close_send(self) -> None:
        if self.send_fd is not None:
            os.close(self.send_fd)
            self.send_fd = None


def _worker(design_fd: int, groups, pipes) -> None:
    """Worker 1 (and, through fork, the others): import, receive the design, render one group,
    send it, leave.

    Leaves with ``os._exit`` so that no exit handler, buffered output or traceback of the parent's
    runs twice.
    """
    code = 1
    children: list[int] = []

    def stop(signum, frame):  # SIGTERM from cancel(): take the other workers along, then go
        for pid in children:
            try:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
            except OSError:
                pass
        os._exit(1)

    try:
        # A worker lives for a second and renders at most three figures, so the cyclic garbage
        # collector has nothing to win here, and its passes over matplotlib's objects cost 0.08 s
        # of the import and 0.06 s of the rendering.
        gc.disable()
        signal.signal(signal.SIGTERM, stop)
        os.setpgid(0, 0)
        for r, _ in pipes:
            os.close(r)
        from . import plots
        from .checks import sweep
        from .design import resolve

        plots.preload()
        with os.fdopen(design_fd, "rb") as f:
            design = pickle.loads(f.read())  # EOF without a design: the error ends this worker
        resolved = resolve(design)
        sw = sweep(resolved)
        mine = 0
        for k in range(1, len(groups)):
            # SIGTERM waits while forking, so that a new worker is always in `children` first
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM})
            pid = os.fork()
            if pid == 0:
                signal.signal(signal.SIGTERM, signal.SIG_DFL)
                children.clear()
                mine = k
            else:
                children.append(pid)
            signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGTERM})
            if pid == 0:
                break
        for k, (_, w) in enumerate(pipes):
            if k != mine:
                os.close(w)
        with os.fdopen(pipes[mine][1], "wb") as f:
            f.write(pickle.dumps(plots.render(resolved, groups[mine], sw)))
        for pid in children:
            os.waitpid(pid, 0)
        code = 0
    finally:
        os._exit(code)

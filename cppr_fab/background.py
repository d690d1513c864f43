"""Render the report figures in forked worker processes while the build makes meshes and files.

Matplotlib's import (about 0.3 s) and the five figures (about 0.7 s) would be most of a build's
time; the meshes, print and laser files do not depend on them. So ``cppr-fab build`` forks a
worker as soon as the design file is loaded, before this process has even imported numpy:

    this process:  import, design, meshes, print and laser files, checks …  collect → report.md
    worker 1:      import matplotlib, design, sweep ─ fork ─ render group 1 ─┐
    worker 2:                                           └─ render group 2 ─┴→ PNG bytes by pipe

Each worker designs the robot itself from the same :class:`~cppr_fab.model.Design` (the design is
deterministic and takes milliseconds), renders its share of :data:`GROUPS` and sends the PNG bytes
back through its own pipe; the two workers form one process group, so :meth:`Figures.cancel` stops
both. Whatever a worker does not deliver (it failed, or this is not Linux, where forking a process
with system frameworks loaded is unsafe) is rendered in this process instead: the bytes are the
same either way. Workers never print: a failure shows only as figures rendered here.

Only the standard library is imported here, so the fork happens before the heavy imports.
"""

from __future__ import annotations

import os
import pickle
import signal
import sys
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .design import Resolved
    from .model import Design

#: The figures each worker renders: about equal render times (0.32 s and 0.38 s on the 2-core
#: reference machine).
GROUPS: tuple[tuple[str, ...], ...] = (
    ("fig_workspace.png", "fig_strain.png"),
    ("fig_shapes.png", "fig_sections.png", "fig_pattern.png"),
)


def _can_fork() -> bool:
    return hasattr(os, "fork") and sys.platform.startswith("linux")


class Figures:
    """The report figures of ``design``: started at construction, collected by :meth:`result`."""

    def __init__(self, design: Design, groups: tuple[tuple[str, ...], ...] = GROUPS):
        self.design, self.groups = design, groups
        self.pid: int | None = None
        self.fds: list[int] = []
        if not _can_fork():
            return
        pipes = [os.pipe() for _ in groups]
        pid = os.fork()
        if pid == 0:
            _worker(design, groups, pipes)  # never returns
        for _, w in pipes:
            os.close(w)
        try:
            os.setpgid(pid, pid)  # also done by the worker: whichever runs first makes the group
        except OSError:
            pass
        self.pid, self.fds = pid, [r for r, _ in pipes]

    def result(self, resolved: Resolved) -> dict[str, bytes]:
        """Figure name → PNG bytes for every figure in the report's order (waits for the workers).

        ``resolved`` is this process's design of the same robot, used for whatever the workers did
        not deliver.
        """
        from .plots import FIGURES, render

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
        if self.pid is not None:
            try:
                os.killpg(self.pid, signal.SIGKILL)
            except OSError:  # the group is gone already
                pass
            os.waitpid(self.pid, 0)
            self.pid = None
        for fd in self.fds:
            os.close(fd)
        self.fds = []


def _worker(design: Design, groups, pipes) -> None:
    """Worker 1 (and, through fork, the others): design, render one group, send it, leave.

    Leaves with ``os._exit`` so that no exit handler, buffered output or traceback of the parent's
    runs twice.
    """
    code = 1
    try:
        os.setpgid(0, 0)
        for r, _ in pipes:
            os.close(r)
        from . import plots
        from .checks import sweep
        from .design import resolve

        plots.preload()
        resolved = resolve(design)
        sw = sweep(resolved)
        mine, children = 0, []
        for k in range(1, len(groups)):
            pid = os.fork()
            if pid == 0:
                mine, children = k, []
                break
            children.append(pid)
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

"""How SIGINT and SIGTERM end a command: one exception, raised once, never inside a commit.

SIGINT raises ``KeyboardInterrupt`` and SIGTERM :class:`Terminated` in the main thread, so both
unwind the command the same way (staging folders removed, locks released) and the command line
prints one line and exits 130 or 143 (:mod:`cppr_fab.app.exits`). The executable installs the
handlers with its first line (:func:`install`, ``cppr_fab/__main__.py``) and keeps them to the
exit; :func:`handled` does the same for one command run inside a longer-lived program.

- Only the first signal is raised: the ones after it, while the command unwinds and reports, are
  dropped, so a second Ctrl-C cannot break the clean-up the first one started or print a
  traceback; once the command has ended (:func:`settled`) they are dropped too, and during the
  interpreter's shutdown they end the process with the command's status (:func:`at_exit`).
- :func:`held` defers both signals across a block (an output's commit and its bookkeeping) and
  raises what arrived when the block ends. It replaces the handlers rather than blocking the
  signals with ``pthread_sigmask``: a mask holds for one thread only, and the kernel hands a
  process's signal to any thread that has it unblocked (the mesh library's worker threads), whose
  C-level handler would still make the main thread raise.
- A signal the process inherited as ignored (``nohup``, a shell's background job) stays ignored.
- An interrupt raised where Python cannot let it propagate (a weakref callback such as the import
  system's module-lock clean-up, a ``__del__``) reaches ``sys.unraisablehook``, which would print
  "Exception ignored in ..." and a traceback and carry on: :func:`install` puts a hook in front
  that prints nothing and keeps it, and :func:`raise_swallowed` raises it at the command's next
  stage (a stage message, never inside :func:`held`); a command that never reaches one ends as
  interrupted when it returns (:func:`cppr_fab.app.exits.outcome`). Sending the signal again from
  the hook would not do: its handler would run inside the hook, whose exceptions are swallowed too.

Python's own handlers run only in the main thread, so in any other thread these do nothing.
"""

from __future__ import annotations

import atexit
import os
import signal
import sys
from contextlib import contextmanager

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Terminated(BaseException):
    """SIGTERM, raised where the process is, so the same unwinding as Ctrl-C cleans up."""


#: what ends a command early, as the ``except`` clauses name it
INTERRUPTS = (KeyboardInterrupt, Terminated)


class _State:
    quiet = False  # a signal was raised, or the command is over: drop what comes now
    raised: int | None = None  # the signal that was raised
    unraisable = sys.unraisablehook  # the hook :func:`_swallowed` stands in front of
    swallowed = False  # the interrupt raised was swallowed by Python (an unraisable exception)


def _exception(signum: int) -> BaseException:
    return KeyboardInterrupt() if signum == signal.SIGINT else Terminated()


def _on_signal(signum, frame):
    if _State.quiet:
        return
    _State.quiet, _State.raised = True, signum
    raise _exception(signum)


def interrupted() -> BaseException | None:
    """The interrupt a signal raised in this command, if one did, whatever became of it.

    An exception raised inside C code can come out as another one: numpy, interrupted while it
    imports ``datetime``, raises ``ImportError`` instead. A command that fails that way after a
    signal was interrupted, and is reported so."""
    return None if _State.raised is None else _exception(_State.raised)


def _main_thread() -> bool:
    """Whether handlers can be set here (only the main thread may; ``threading`` is not imported
    for this: it would lengthen the executable's start before its handlers are in)."""
    try:
        signal.signal(signal.SIGINT, signal.getsignal(signal.SIGINT))
    except (ValueError, TypeError):  # another thread; or a handler not set from Python (None)
        return False
    return True


def _swallowed(unraisable) -> None:
    """``sys.unraisablehook`` in front of Python's: an interrupt our handler raised where it could
    not propagate is kept for :func:`raise_swallowed`, silently (module docstring); anything else
    goes to the hook it replaced."""
    if isinstance(unraisable.exc_value, INTERRUPTS) and _State.raised is not None:
        _State.swallowed = True
        return
    _State.unraisable(unraisable)


def raise_swallowed() -> None:
    """Raise the interrupt Python swallowed (:func:`_swallowed`), once; nothing if there is none."""
    if _State.swallowed:
        _State.swallowed = False
        raise _exception(_State.raised)


def install() -> None:
    """Handle SIGINT and SIGTERM from now to the end of the process (the executable's first step)."""
    if _main_thread():
        for s in SIGNALS:
            if signal.getsignal(s) is not signal.SIG_IGN:
                signal.signal(s, _on_signal)
        if sys.unraisablehook is not _swallowed:
            _State.unraisable, sys.unraisablehook = sys.unraisablehook, _swallowed


def ended_early(e: BaseException) -> int:
    """For ``e``, raised before a command began (while Python imports, while arguments are parsed):
    an interrupt is reported in one line and gives its exit status; anything else is raised again."""
    e = e if isinstance(e, INTERRUPTS) else interrupted()
    if e is None:
        raise
    print("cppr-fab: interrupted; nothing written", file=sys.stderr, flush=True)
    return exit_status(e)


def exit_status(e: BaseException) -> int:
    """The exit status of a command ended by ``e`` (one of :data:`INTERRUPTS`): 128 + the signal."""
    return 128 + (signal.SIGTERM if isinstance(e, Terminated) else signal.SIGINT)


def settled() -> None:
    """The command is over (its result written and reported): later signals are dropped."""
    _State.quiet = True


def leave(code: int) -> None:
    """End the executable with ``code`` (standard output and error flushed by the caller).

    After an interrupt the process leaves at once (``os._exit``): CPython ends a process whose
    ``KeyboardInterrupt`` it saw escape any code it ran, even code nested in an import that the
    command then recovered from, by killing itself with SIGINT after shutdown (exit -2 instead of
    130), and an interrupted command has nothing left to tidy. Otherwise the interpreter shuts
    down as usual, guarded by :func:`at_exit`."""
    if interrupted() is not None:
        os._exit(code)
    at_exit(code)
    raise SystemExit(code)


def at_exit(code: int) -> None:
    """The executable has ended with ``code`` and said so. While the interpreter shuts down, a
    signal then ends the process at once with that status and prints nothing: during the wait for
    threads (``threading``'s shutdown, where a ``KeyboardInterrupt`` would print a traceback) the
    handler leaves with ``os._exit``; from the ``atexit`` callbacks on, when Python is about to put
    the default handlers back (which would let a last signal kill the process, exit -2 or -15),
    both signals are ignored for the few milliseconds that remain."""
    def end(signum, frame):
        os._exit(code)

    def ignore():
        for s in SIGNALS:
            signal.signal(s, signal.SIG_IGN)

    for s in SIGNALS:
        if signal.getsignal(s) not in (signal.SIG_IGN, None):
            signal.signal(s, end)
    atexit.register(ignore)  # registered last, so run first of the atexit callbacks


@contextmanager
def handled():
    """:func:`install` for the block, then the handlers and state as they were (a command run by
    a test or a notebook). Inside the executable, whose handlers are installed already, nothing."""
    if not _main_thread() or signal.getsignal(signal.SIGINT) is _on_signal:
        yield
        return
    before = {s: signal.getsignal(s) for s in SIGNALS}
    state = _State.quiet, _State.raised, _State.swallowed, _State.unraisable, sys.unraisablehook
    _State.quiet, _State.raised, _State.swallowed = False, None, False
    install()
    try:
        yield
    finally:
        for s, h in before.items():
            if h is not None:  # None: a handler not set from Python; leave ours
                signal.signal(s, h)
        _State.quiet, _State.raised, _State.swallowed, _State.unraisable, sys.unraisablehook = state


@contextmanager
def held():
    """SIGINT and SIGTERM wait until the block has ended; the first that arrived is then raised.

    The block's own exception, if any, gives way to that signal's (an interrupt is what the user
    asked for last)."""
    if not _main_thread():
        yield
        return
    arrived: list[int] = []
    before = {s: signal.getsignal(s) for s in SIGNALS}
    for s, h in before.items():
        if h not in (signal.SIG_IGN, None):
            signal.signal(s, lambda signum, frame: arrived.append(signum))
    try:
        yield
    finally:
        for s, h in before.items():
            if h not in (signal.SIG_IGN, None):
                signal.signal(s, h)
        if arrived:
            signal.raise_signal(arrived[0])  # the handler it would have met raises (or drops) it now

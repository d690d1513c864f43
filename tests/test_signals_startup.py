"""SIGINT and SIGTERM from the executable's first line to its exit: one true line, 130 or 143, no traceback.

The instants are counted from the moment the process has cppr-fab's handlers: Linux shows the
signals a process catches in /proc/<pid>/status (SigCgt), and only cppr-fab catches SIGTERM. Before
that moment the process is the Python interpreter starting (and its site packages), which no
code of cppr-fab can handle; ``bench/bench_startup_signals.py`` measures how long that is. From it,
a signal 0, 50, 100 and 200 ms later lands while Python imports the command line and numpy, while
arguments are parsed, or in the command: every one must end the same way.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from helpers import ROOT, catches
from test_interrupt import session_members

pytestmark = pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs Linux /proc")

TABLE1 = ROOT / "templates" / "table1_nitinol.json"


def _start(args: list[str], script: str | None = None) -> subprocess.Popen:
    cmd = [sys.executable, "-c", script, *args] if script else [sys.executable, "-m", "cppr_fab", *args]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)


def _handled(proc: subprocess.Popen, timeout: float = 60) -> None:
    """Wait (polling every 0.2 ms) until ``proc`` has cppr-fab's SIGTERM handler."""
    deadline = time.monotonic() + timeout
    while not catches(proc.pid, signal.SIGTERM):
        assert proc.poll() is None, "the command ended before its handlers were seen"
        assert time.monotonic() < deadline, "no SIGTERM handler within the timeout"
        time.sleep(0.0002)


@pytest.fixture(scope="module")
def long_check(tmp_path_factory) -> Path:
    """A design whose check runs for many seconds (2 000 notches designed and checked)."""
    data = json.loads((ROOT / "templates" / "design3_hexagon_arc160.json").read_text())
    data["target"]["n"] = 2000
    path = tmp_path_factory.mktemp("long") / "long.json"
    path.write_text(json.dumps(data))
    return path


@pytest.mark.parametrize("delay", [0.0, 0.05, 0.1, 0.2])
@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)], ids=["SIGINT", "SIGTERM"])
def test_a_signal_early_in_the_executable_is_one_line_and_128_plus_the_signal(sig, code, delay, long_check):
    proc = _start(["check", str(long_check)])
    try:
        _handled(proc)
        time.sleep(delay)
        assert proc.poll() is None, "the check ended before the signal"
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == code, err
    assert err == "cppr-fab: interrupted; nothing written\n", err
    assert out == "" and session_members(proc.pid) == []


def test_a_signal_anywhere_in_the_first_300_ms_is_one_line_and_128_plus_the_signal(long_check):
    """A sweep across the start-up, 20 ms apart, SIGINT and SIGTERM in turn: whatever Python is
    importing when the signal lands (an interrupt inside a C extension's import can surface as an
    ImportError), the end is the same."""
    wrong = []
    for k, delay in enumerate([0.01 + 0.02 * i for i in range(15)]):
        sig, code = (signal.SIGINT, 130) if k % 2 == 0 else (signal.SIGTERM, 143)
        proc = _start(["check", str(long_check)])
        try:
            _handled(proc)
            time.sleep(delay)
            proc.send_signal(sig)
            out, err = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
        if (proc.returncode, err, out) != (code, "cppr-fab: interrupted; nothing written\n", ""):
            wrong.append((delay, sig, proc.returncode, err[-300:]))
    assert wrong == []


@pytest.mark.parametrize("second", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_second_signal_while_the_first_unwinds_changes_nothing(second, long_check):
    """Ctrl-C twice (or Ctrl-C, then a SIGTERM): the first decides; no second line, no traceback."""
    proc = _start(["check", str(long_check)])
    try:
        _handled(proc)
        time.sleep(0.1)
        proc.send_signal(signal.SIGINT)
        for _ in range(5):
            time.sleep(0.002)
            if proc.poll() is None:
                proc.send_signal(second)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert err == "cppr-fab: interrupted; nothing written\n", err


SHUTDOWN = """
import signal, sys, threading, time
from cppr_fab.app import cli
def wait():  # a thread the interpreter waits for at shutdown (threading._shutdown), which makes that
    # window long enough to aim at; it blocks the two signals, so the kernel hands them to the main thread
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    time.sleep(60)
threading.Thread(target=wait).start()
from cppr_fab.app import signals
_leave, _marker = signals.leave, sys.argv[1]
def leave(code):  # the command is over and settled: mark it (a file, so stdout and stderr stay the command's)
    open(_marker, "w").close()
    _leave(code)
signals.leave = leave
sys.argv = ["cppr-fab", *sys.argv[2:]]
cli.run()
"""


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_during_the_interpreters_shutdown_ends_it_with_the_commands_status(sig, tmp_path):
    """After the command has printed its result, the interpreter waits for threads: a signal
    there ends the process at once with the command's own status, and prints nothing.

    The command is over when the script's marker file appears (written as the executable leaves,
    after it has settled): its summary line alone is no sign, since a long listing flushes the
    pipe's buffer, summary and all, while the command is still returning."""
    marker = tmp_path / "leaving"
    proc = _start([str(marker), "check", str(TABLE1)], script=SHUTDOWN)
    try:
        lines = []
        while not (lines and lines[-1].endswith(" fail\n")):  # the check's summary
            line = proc.stdout.readline()
            assert line, proc.stderr.read()
            lines.append(line)
        deadline = time.monotonic() + 60
        while not marker.exists():
            assert proc.poll() is None and time.monotonic() < deadline, "the command never left"
            time.sleep(0.001)
        assert proc.poll() is None  # still waiting for the thread
        started = time.monotonic()
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert time.monotonic() - started < 20  # not the thread's 60 s
    assert proc.returncode == 0, err
    assert err == "" and out == ""


def test_python_m_installs_the_handlers_before_the_command_line_is_imported():
    """``python -m cppr_fab`` puts the handlers in before importing ``cppr_fab.app.cli`` (and with
    it argparse and the commands), so that import is covered too."""
    probe = ("import sys, signal, runpy\n"
             "import cppr_fab.app.signals as s\n"
             "real = s.install\n"
             "def spy():\n"
             "    real()\n"
             "    print('cli imported' if 'cppr_fab.app.cli' in sys.modules else 'cli not imported', file=sys.stderr)\n"
             "s.install = spy\n"
             "sys.argv = ['cppr_fab', '--version']\n"
             "runpy.run_module('cppr_fab', run_name='__main__')\n")
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and r.stderr.splitlines()[0] == "cli not imported", r.stderr


_SWALLOWED = """
import gc, os, signal, sys, weakref
from cppr_fab.app import signals
signals.install()
sig = getattr(signal, sys.argv[1])

class Held:
    pass

def callback(ref):  # a weakref callback, as importlib's module-lock clean-up is one
    os.kill(os.getpid(), sig)
    for _ in range(100):  # the handler runs here and raises: Python can only report it as unraisable
        pass

held = Held()
ref = weakref.ref(held, callback)
del held
for _ in range(100000):
    pass
from cppr_fab.app.cli_common import Progress

stage = Progress(True, 2)
try:
    stage("the next stage")  # where the command meets the swallowed interrupt
    print("not interrupted")
except signals.INTERRUPTS as e:
    print("interrupted once:", type(e).__name__)
    stage("the stage after")  # raised once only
"""


@pytest.mark.parametrize("name", ["SIGINT", "SIGTERM"])
def test_an_interrupt_raised_inside_a_weakref_callback_is_delivered_again_and_prints_nothing(name):
    """The start-up sweep once caught SIGINT landing in importlib's module-lock weakref callback:
    Python printed "Exception ignored in ..." with a traceback and went on. The interrupt must
    instead be kept silently and end the command at its next stage, once."""
    r = subprocess.run([sys.executable, "-c", _SWALLOWED, name], capture_output=True, text=True, timeout=60)
    want = "KeyboardInterrupt" if name == "SIGINT" else "Terminated"
    assert (r.returncode, r.stdout, r.stderr) == (0, f"interrupted once: {want}\n", "")

"""Ctrl-C and SIGTERM during a build: one line, exit 130 / 143, no traceback, DIR/<name> unchanged, no process left."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from helpers import ROOT, output_entries

TABLE1 = ROOT / "templates" / "table1_nitinol.json"
NAME = "table1_nitinol"
#: the builds' progress lines are what the tests wait for: asked for through the pipe
PROGRESS_ENV = {**os.environ, "CPPR_FAB_PROGRESS": "1"}


def session_members(sid: int) -> list[int]:
    """Live processes of session ``sid`` (Linux /proc): what a command started in its own session left."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()  # state, ppid, pgrp, session, …
        except OSError:
            continue
        if int(fields[3]) == sid and fields[0] != "Z":
            out.append(int(stat.parent.name))
    return out


def _digest(folder) -> str:
    h = hashlib.sha256()
    for p in sorted(folder.iterdir()):
        h.update(p.name.encode() + p.read_bytes())
    return h.hexdigest()


def _wait_for(proc, stage: str, timeout: float = 120) -> None:
    """Read the build's progress lines until ``stage`` is announced."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        if stage in line:
            return
        assert line, f"the build ended before {stage!r}"
    raise AssertionError(f"no {stage!r} within {timeout} s")


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("built") / "out"
    first = subprocess.run([sys.executable, "-m", "cppr_fab", "build", "--no-step", str(TABLE1), "-q", "-o", str(out)],
                           capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stderr
    return out


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)], ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("stage", ["meshes", "writing print files", "writing the report"])
def test_an_interrupted_build_says_so_exits_128_plus_the_signal_and_changes_nothing(sig, code, stage, built,
                                                                                   tmp_path):
    out = tmp_path / "out"
    shutil.copytree(built, out, symlinks=True)  # an earlier complete build
    before = (os.lstat(out / NAME).st_ino, _digest(out / NAME))
    # its own session: the signal goes to the build alone, and the group shows whatever it started
    proc = subprocess.Popen([sys.executable, "-m", "cppr_fab", "build", "--no-step", str(TABLE1), "-o", str(out)], env=PROGRESS_ENV,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        _wait_for(proc, stage)
        proc.send_signal(sig)
        rest_out, rest_err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == code, rest_err
    assert "Traceback" not in rest_err
    lines = [ln for ln in rest_err.splitlines() if not ln.startswith("[")]  # progress lines aside
    assert lines == [f"cppr-fab: interrupted; {out / NAME} unchanged"], rest_err
    assert rest_out == ""
    assert (os.lstat(out / NAME).st_ino, _digest(out / NAME)) == before
    assert session_members(proc.pid) == [], "a process cppr-fab started outlived it"
    # what the interrupted build staged is removed by itself (the with-block unwinds)
    assert sorted(p.name for p in out.iterdir()) == output_entries(out, NAME)


def test_an_interrupted_command_that_writes_nothing_says_so(tmp_path):
    data = json.loads((ROOT / "templates" / "design3_hexagon_arc160.json").read_text())
    data["target"]["n"] = 2000  # designing and checking 2 000 notches takes many seconds
    design = tmp_path / "long.json"
    design.write_text(json.dumps(data))
    proc = subprocess.Popen([sys.executable, "-m", "cppr_fab", "check", str(design)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    time.sleep(2.0)
    assert proc.poll() is None, "the check ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and err == "cppr-fab: interrupted; nothing written\n", err
    assert out == "" and session_members(proc.pid) == []


def _waits_for_a_lock(pid: int, timeout: float = 120) -> bool:
    """Whether process ``pid`` comes to block on a lock (Linux /proc/locks lists a waiter with
    "->" before the lock's type)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for line in Path("/proc/locks").read_text().splitlines():
            fields = line.split()
            if "->" in fields and fields[fields.index("->") + 4] == str(pid):
                return True
        time.sleep(0.05)
    return False


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)], ids=["SIGINT", "SIGTERM"])
def test_a_build_interrupted_while_it_waits_for_the_lock_changes_nothing(sig, code, built, tmp_path):
    import fcntl

    out = tmp_path / "out"
    shutil.copytree(built, out, symlinks=True)
    before = (os.lstat(out / NAME).st_ino, _digest(out / NAME))
    holder = os.open(out / ".cppr-fab" / f"{NAME}@lock", os.O_RDWR)  # another build of the name holds the lock
    fcntl.flock(holder, fcntl.LOCK_EX)
    try:
        proc = subprocess.Popen([sys.executable, "-m", "cppr_fab", "build", "--no-step", str(TABLE1), "-o", str(out)],
                                env=PROGRESS_ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                start_new_session=True)
        try:
            _wait_for(proc, "running checks")  # the stage before the one that takes the lock
            assert _waits_for_a_lock(proc.pid), "the build did not wait for the lock"
            proc.send_signal(sig)
            rest_out, rest_err = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
    finally:
        os.close(holder)
    assert proc.returncode == code, rest_err
    assert [ln for ln in rest_err.splitlines() if not ln.startswith("[")] == [
        f"cppr-fab: interrupted; {out / NAME} unchanged"], rest_err
    assert rest_out == "" and "Traceback" not in rest_err
    assert (os.lstat(out / NAME).st_ino, _digest(out / NAME)) == before
    assert session_members(proc.pid) == []
    assert sorted(p.name for p in out.iterdir()) == output_entries(out, NAME)  # it staged nothing

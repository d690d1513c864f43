"""A build whose files cannot be written (a full disk, a permission) names the path the user asked for.

The failure is made at the lowest level the build writes through (``Path.write_bytes``), the way
the OS reports it: a full disk fails in ``write(2)``/``close(2)`` with no file name (here by
writing to /dev/full, whose every write is ENOSPC), a refused ``open(2)`` names the file it was
given, which is inside the hidden staging folder ``DIR/.cppr-fab/<name>@stage-…``. Either way the message must
name ``DIR/<name>/<file>`` with the OS's reason, the exit status is the CLI's for an output that
could not be written (2), and the earlier output stays as it was.
"""

from __future__ import annotations

import errno
import os
import pathlib

import pytest

from cppr_fab.app.cli import main
from cppr_fab.app.exits import EXIT_BAD_INPUT
from helpers import ROOT, output_entries

TABLE1 = ROOT / "templates" / "table1_nitinol.json"
ROBOT = ROOT / "templates" / "sec5_two_segment_nitinol.json"
SEG1 = f"{ROBOT.stem}_seg1"
FULL_DISK = os.strerror(errno.ENOSPC)
REFUSED = os.strerror(errno.EACCES)


def _fail_writing(monkeypatch, out: pathlib.Path, name: str, rel: str, how: str) -> None:
    """Make the build's write of ``rel`` (relative to the output folder) fail as the OS would."""
    real = pathlib.Path.write_bytes
    staging = f"{name}@stage-"

    def write_bytes(self, data):
        parts = pathlib.Path(os.path.relpath(self, out / ".cppr-fab")).parts
        if parts and parts[0].startswith(staging) and "/".join(parts[1:]) == rel:
            if how == "full disk":
                return real(pathlib.Path("/dev/full"), data)  # the kernel's own ENOSPC, no file name
            raise PermissionError(errno.EACCES, REFUSED, str(self))  # what open(2) on it raises
        return real(self, data)

    monkeypatch.setattr(pathlib.Path, "write_bytes", write_bytes)


def _contents(folder: pathlib.Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.mark.parametrize("design,rel,how,shown", [
    (TABLE1, "inner.stl", "full disk", "inner.stl"),  # through StagingFolder.write
    (TABLE1, "report.md", "refused", "report.md"),  # the report writer, through the same write
    (TABLE1, "report.md", "full disk", "report.md"),  # no file name from the OS: the write names it
    (TABLE1, "fig_parts.png", "full disk", "fig_parts.png"),  # a figure (built with figures)
    (ROBOT, f"{SEG1}/outer.stl", "full disk", f"{SEG1}/outer.stl"),  # a segment's PlainFolder.write
    (ROBOT, f"{SEG1}/outer.stl", "refused", f"{SEG1}/outer.stl"),
    (ROBOT, f"{SEG1}/report.md", "refused", f"{SEG1}/report.md"),
    (ROBOT, "assembly.3mf", "full disk", "assembly.3mf"),  # the robot's own StagingFolder.write
], ids=lambda v: v.stem if isinstance(v, pathlib.Path) else str(v))
def test_an_unwritable_file_is_named_under_the_output_folder_and_the_earlier_output_stays(
        design, rel, how, shown, tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    name = design.stem
    figures = [] if rel.endswith(".png") else ["--no-figures"]
    args = ["build", "--no-step", str(design), "-q", *figures, "-o", str(out)]
    assert main(args) == 0
    dest = out / name
    inode, before = os.lstat(dest).st_ino, _contents(dest)
    assert rel in before  # the file the failure is aimed at is one the build writes
    capsys.readouterr()

    _fail_writing(monkeypatch, out, name, rel, how)
    assert main(args) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    reason = FULL_DISK if how == "full disk" else REFUSED
    expected = dest / shown
    assert err.strip() == f"cppr-fab: {reason}: {expected}", err
    assert ".cppr-fab" not in err and "Traceback" not in err
    monkeypatch.undo()
    # nothing of the failed build is left: the same folder, the same files, no staging folder
    assert os.lstat(dest).st_ino == inode and _contents(dest) == before
    assert sorted(p.name for p in out.iterdir()) == output_entries(out, name)


def test_an_output_folder_that_cannot_take_the_lock_is_named_not_the_lock_file(tmp_path, monkeypatch, capsys):
    """The first thing written is the hidden lock ``DIR/.cppr-fab/<name>@lock``; a permission
    refused there names DIR/<name> (the output cannot be written), and leaves nothing behind."""
    out = tmp_path / "out"
    real = os.open

    def refuse_lock(path, *a, **k):
        if str(path).endswith(f"{TABLE1.stem}@lock"):
            raise PermissionError(errno.EACCES, REFUSED, str(path))
        return real(path, *a, **k)

    monkeypatch.setattr(os, "open", refuse_lock)
    assert main(["build", "--no-step", str(TABLE1), "-q", "--no-figures", "-o", str(out)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err.strip() == f"cppr-fab: {REFUSED}: {out / TABLE1.stem}", err
    assert sorted(p.name for p in out.iterdir()) == []  # the hidden folder it made is removed again

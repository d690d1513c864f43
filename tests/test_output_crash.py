"""kill -9 at every stage of a build: DIR/<name> is always one complete build, and the next build tidies up.

The killed build runs in a subprocess that replaces the inert hook :func:`cppr_fab.app.output.checkpoint`
(and the progress callback, for the stages before any output exists) with one that SIGKILLs the
process at the named stage. It builds a variant of the design (another description), so the
folder DIR/<name> shows whether it is the earlier build or the new one.

Both commits are killed: the atomic exchange, and the two renames of a platform without one
(forced here by hiding the C library's call), whose cut between the renames leaves DIR/<name>
missing until the next build of the name repairs it before anything else.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys

import pytest

from helpers import output_entries, template

NAME = "table1_nitinol"
PROGRESS = ["resolving the notch table", "meshes", "running checks", "writing print files", "writing laser jobs",
            "writing the report"]  # a part of each progress message
OUTPUT = ["staging created", "wrote outer.stl", "wrote report.json", "staged", "recorded", "committed",
          "cleaned up"]
COMMIT = ["staged", "recorded", "moved aside", "committed", "cleaned up"]  # the two-rename commit's steps
NEW = {"committed", "cleaned up"}  # killed there, DIR/<name> is the new build

KILLER = """
import os, signal, sys
from cppr_fab.app import cli, output, renames
mode, stage = sys.argv[1], sys.argv[2]
if mode == "two renames":
    renames._RENAME = None
def die(reached):
    if reached:
        os.kill(os.getpid(), signal.SIGKILL)
output.checkpoint = lambda name: die(name == stage)
report = cli._Progress.__call__
cli._Progress.__call__ = lambda self, message: (die(stage in message), report(self, message))
sys.argv = ["cppr-fab", *sys.argv[3:]]
sys.exit(cli.main())
"""


def _build(design, out, stage=None, mode="exchange") -> subprocess.CompletedProcess:
    args = ["build", "--no-step", str(design), "-q", "--no-figures", "-o", str(out)]
    cmd = [sys.executable, "-c", KILLER, mode, stage, *args] if stage else [sys.executable, "-m", "cppr_fab", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300)


def _content(folder) -> dict[str, str]:
    """Every file of an output folder by its hash; asserts the folder is complete (report.json lists it)."""
    names = sorted(p.name for p in folder.iterdir())
    report = json.loads((folder / "report.json").read_text())
    assert sorted(report["files"]) == names, "an incomplete output folder"
    return {n: hashlib.sha256((folder / n).read_bytes()).hexdigest() for n in names}


@pytest.fixture(scope="module")
def designs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("crash")
    old = tmp / "old.json"
    old.write_text(json.dumps(template(NAME)))
    new = tmp / "new.json"
    new.write_text(json.dumps({**template(NAME), "description": "the build that gets killed"}))
    refs = {}
    for key, path in (("old", old), ("new", new)):
        assert _build(path, tmp / key).returncode == 0
        refs[key] = _content(tmp / key / NAME)
    assert refs["old"] != refs["new"]
    return old, new, refs, tmp / "old"


CASES = [("exchange", stage) for stage in PROGRESS + OUTPUT] + [("two renames", stage) for stage in COMMIT]


def _left(out) -> set[str]:
    """What a build of NAME left beside its output (staging folders, earlier versions, records)."""
    return ({p.name for p in out.iterdir()} - {NAME, ".cppr-fab"}) | (
        {p.name for p in (out / ".cppr-fab").iterdir()} - {f"{NAME}@lock", f"{NAME}@record"})


@pytest.mark.parametrize("mode, stage", CASES, ids=[f"{m}-{s}" for m, s in CASES])
def test_kill_9_at_every_stage_leaves_one_complete_output_and_the_next_build_cleans_up(mode, stage, designs,
                                                                                     tmp_path):
    old, new, refs, built = designs
    out = tmp_path / "out"
    shutil.copytree(built, out, symlinks=True)  # an earlier complete build
    killed = _build(new, out, stage, mode)
    assert killed.returncode == -signal.SIGKILL, killed.stderr  # it really died at that stage
    dest = out / NAME
    if stage == "moved aside":  # the one instant a platform without an exchange has no DIR/<name>
        assert not os.path.lexists(dest)
    else:
        # before the exchange DIR/<name> is the earlier build, after it the new one
        assert _content(dest) == refs["new" if stage in NEW else "old"]
    if stage in OUTPUT[:OUTPUT.index("committed")] or stage == "moved aside":
        assert _left(out)  # a killed build leaves its staging folder (and record, or earlier version)
    again = _build(old, out)
    assert again.returncode == 0, again.stderr
    assert _content(dest) == refs["old"]
    assert sorted(p.name for p in out.iterdir()) == output_entries(out, NAME)


def test_a_half_done_two_rename_commit_is_repaired_before_anything_else(designs, tmp_path):
    """Killed between the renames, then the next build killed as soon as it has its staging folder:
    the repair came first, so DIR/<name> is the earlier build again, complete."""
    old, new, refs, built = designs
    out = tmp_path / "out"
    shutil.copytree(built, out, symlinks=True)
    assert _build(new, out, "moved aside", "two renames").returncode == -signal.SIGKILL
    assert not os.path.lexists(out / NAME)
    assert _build(new, out, "staging created", "two renames").returncode == -signal.SIGKILL
    assert _content(out / NAME) == refs["old"]

"""An interrupt at every checkpoint of a build: DIR/<name> is the complete earlier or the complete new
build, never neither, and the one line printed says which.

The checkpoints are found, not listed: a first build records every call of the hook
:func:`cppr_fab.app.output.checkpoint` and of the progress callback, and each test interrupts a
build at one of them, in three ways:

- ``KeyboardInterrupt`` raised by the hook itself: an exception at that very point, even inside
  the commit's held-signals block (what no signal can do there, but a bug could), so whether the
  build committed must be read from the file system;
- SIGINT and SIGTERM delivered to the process there (``signal.raise_signal``): the real path, through
  the command's handlers; inside the commit the signal waits until the commit and its bookkeeping
  are done, then ends the command.

Both commits are covered: the atomic exchange and the two renames of a platform without one.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import signal

import pytest

from cppr_fab.app import cli, output, renames
from cppr_fab.app.cli import main
from helpers import output_entries, uniform_design

DESIGN = uniform_design(2, cut="radial")  # a laser design: every kind of file, and quick to build
NAME = DESIGN["name"]
#: the commit's steps; from "staged" on the two commits differ
COMMIT = ["staged", "recorded", "moved aside", "committed", "cleaned up"]
#: where DIR/<name> is the new build once the interrupt has ended the command: for an exception at
#: the hook, from the exchange on; for a signal, from the held block's start (it waits for the commit)
NEW_AFTER_RAISE = {"committed", "cleaned up"}
NEW_AFTER_SIGNAL = {"recorded", "moved aside", "committed", "cleaned up"}
HOWS = {"KeyboardInterrupt": 130, "SIGINT": 130, "SIGTERM": 143}


def _content(folder) -> dict[str, str]:
    names = sorted(p.name for p in folder.iterdir())
    assert sorted(json.loads((folder / "report.json").read_text())["files"]) == names, "incomplete"
    return {n: hashlib.sha256((folder / n).read_bytes()).hexdigest() for n in names}


def _argv(design, out):
    return ["build", "--no-step", str(design), "-q", "--no-figures", "-o", str(out)]


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    """The earlier and the new design, an output of the earlier, both builds' files, and every
    checkpoint of a build of the new one over the earlier, per commit."""
    tmp = tmp_path_factory.mktemp("checkpoints")
    old, new = tmp / "old.json", tmp / "new.json"
    old.write_text(json.dumps(DESIGN))
    new.write_text(json.dumps({**DESIGN, "description": "the build that gets interrupted"}))
    refs, stages = {}, {}
    for key, path in (("old", old), ("new", new)):
        assert main(_argv(path, tmp / key)) in (0, 1)
        refs[key] = _content(tmp / key / NAME)
    assert refs["old"] != refs["new"]
    mp = pytest.MonkeyPatch()
    progress = cli._Progress.__call__
    try:
        for mode in ("exchange", "two renames"):
            if mode == "two renames":
                mp.setattr(renames, "_RENAME", None)
            seen: list[str] = []
            mp.setattr(output, "checkpoint", seen.append)
            mp.setattr(cli._Progress, "__call__", lambda self, m: (seen.append(m), progress(self, m)))
            out = tmp / f"probe-{mode}"
            shutil.copytree(tmp / "old", out)
            assert main(_argv(new, out)) in (0, 1)
            stages[mode] = list(dict.fromkeys(seen))
    finally:
        mp.undo()
    return old, new, refs, tmp / "old", stages


def test_the_checkpoints_cover_the_whole_build(world):
    stages = world[4]
    for mode in stages:
        assert stages[mode][0].startswith("resolving") and stages[mode][-1] == "cleaned up"
        assert {"staging created", "wrote report.json", "wrote outer.nc", "writing the report"} <= set(stages[mode])
    assert "moved aside" in stages["two renames"] and "moved aside" not in stages["exchange"]
    assert [s for s in stages["two renames"] if s != "moved aside"] == stages["exchange"]


def _interrupted_at(stage, how, new, out, monkeypatch, capsys) -> tuple[int, str]:
    """Build ``new`` into ``out``, interrupted (``how``) at the first call of ``stage``."""
    hit = []

    def interrupt(name):
        if name == stage and not hit:
            hit.append(name)
            if how == "KeyboardInterrupt":
                raise KeyboardInterrupt
            signal.raise_signal(signal.SIGINT if how == "SIGINT" else signal.SIGTERM)

    with monkeypatch.context() as mp:
        mp.setattr(output, "checkpoint", interrupt)
        progress = cli._Progress.__call__
        mp.setattr(cli._Progress, "__call__", lambda self, m: (interrupt(m), progress(self, m)))
        capsys.readouterr()
        code = main(_argv(new, out))
    assert hit == [stage]
    return code, capsys.readouterr().err


@pytest.mark.parametrize("how", HOWS)
@pytest.mark.parametrize("mode", ["exchange", "two renames"])
def test_an_interrupt_at_every_checkpoint_keeps_one_complete_output_and_says_which(mode, how, world, tmp_path,
                                                                                 monkeypatch, capsys):
    old, new, refs, built, stages = world
    if mode == "two renames":
        monkeypatch.setattr(renames, "_RENAME", None)
    # before the commit the two modes are the same build (covered under "exchange")
    where = stages[mode] if mode == "exchange" else [s for s in stages[mode] if s in COMMIT]
    wrong = []
    for k, stage in enumerate(where):
        out = tmp_path / f"out{k}"
        shutil.copytree(built, out)
        code, err = _interrupted_at(stage, how, new, out, monkeypatch, capsys)
        dest = out / NAME
        expect_new = stage in (NEW_AFTER_RAISE if how == "KeyboardInterrupt" else NEW_AFTER_SIGNAL)
        line = (f"cppr-fab: interrupted after {dest} was written" if expect_new
                else f"cppr-fab: interrupted; {dest} unchanged")
        try:
            now = _content(dest)  # complete, whichever it is
            left = sorted(p.name for p in out.iterdir()) == output_entries(out, NAME)  # nothing left behind
        except (AssertionError, OSError) as e:
            wrong.append(f"{stage}: {e!r}")
            continue
        if (code, err.splitlines(), now == refs["new" if expect_new else "old"], left) != (HOWS[how], [line], True, True):
            wrong.append(f"{stage}: exit {code}, {err!r}, the {'new' if now == refs['new'] else 'old'} build, "
                         f"left over: {not left}")
    assert wrong == []
    assert len(where) >= (20 if mode == "exchange" else 5)
    assert main(_argv(old, out)) in (0, 1)  # the next build after all that is an ordinary one
    assert _content(out / NAME) == refs["old"]

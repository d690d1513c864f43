"""A refused build writes nothing at all, and no build writes through a link.

Every refusal (exit 2, the path named) leaves the -o folder exactly as it was: the same entries,
bytes, link targets and modification times, the folder's own included, so no lock file or hidden
folder was made even for a moment. Links planted where cppr-fab keeps its lock, record, staging
folders or earlier versions, aimed at a victim folder outside -o, are refused or removed as links:
the victim's every entry (names, bytes, mtimes) is the same afterwards.
"""

from __future__ import annotations

import copy
import hashlib
import json
import os
import shutil
import stat

import pytest

from cppr_fab.app.cli import main
from helpers import output_entries, uniform_design

DESIGN = uniform_design(2, cut="radial")
NAME = DESIGN["name"]


def tree(root) -> dict:
    """Everything under ``root`` and ``root`` itself, read with lstat (no link followed): per
    entry its type, modification time, size and bytes or link target."""
    def one(p):
        st = os.lstat(p)
        kind = stat.S_IFMT(st.st_mode)
        body = (os.readlink(p) if stat.S_ISLNK(st.st_mode) else
                hashlib.sha256(open(p, "rb").read()).hexdigest() if stat.S_ISREG(st.st_mode) else None)
        return kind, st.st_mtime_ns, st.st_size if not stat.S_ISDIR(st.st_mode) else None, body

    out = {".": one(root)}
    for dirpath, dirs, files in os.walk(root):  # os.walk does not descend into links
        for n in dirs + files:
            p = os.path.join(dirpath, n)
            out[os.path.relpath(p, root)] = one(p)
    return out


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """A design file and an -o folder holding its finished build (copied into each test)."""
    tmp = tmp_path_factory.mktemp("refusals")
    design = tmp / "design.json"
    design.write_text(json.dumps(DESIGN))
    assert main(["build", "--no-step", str(design), "-q", "--no-figures", "-o", str(tmp / "out")]) in (0, 1)
    return design, tmp / "out"


@pytest.fixture
def victim(tmp_path):
    """A folder outside -o that a planted link aims at."""
    v = tmp_path / "victim"
    (v / "sub").mkdir(parents=True)
    (v / "secret.txt").write_text("do not touch")
    (v / "sub" / "x.bin").write_bytes(bytes(range(256)))
    return v


def _plant(case: str, out, victim, design) -> tuple[str, str]:
    """Make ``case`` in ``out``; the path the refusal must name and a part of its reason."""
    dest, hidden = out / NAME, out / ".cppr-fab"
    if case == "output is a file":
        shutil.rmtree(dest)
        dest.write_text("my notes")
        return str(dest), "is a file, not an output folder"
    if case == "output is a foreign link":
        shutil.rmtree(dest)
        os.symlink(victim, dest)
        return str(dest), "that cppr-fab did not make"
    if case == "output is a dangling link":
        shutil.rmtree(dest)
        os.symlink("nowhere", dest)
        return str(dest), "that cppr-fab did not make"
    if case == "output is a foreign folder":
        shutil.rmtree(dest)
        dest.mkdir()
        (dest / "thesis.tex").write_text("…")
        return str(dest), "no report.json of cppr-fab in it"
    if case == "output holds a file the user added":
        (dest / "notes.txt").write_text("mine")
        return str(dest), "notes.txt in it is not a file cppr-fab wrote"
    if case == "output holds a link":
        os.symlink(victim / "secret.txt", dest / "secret.txt")
        return str(dest), "secret.txt in it is a symbolic link"
    if case == "output holds a pipe":
        os.mkfifo(dest / "fifo")
        return str(dest), "fifo in it is not a regular file"
    if case == "older output with a stray file":
        for p in hidden.iterdir():
            p.unlink()
        hidden.rmdir()
        (dest / "notes.txt").write_text("mine")
        return str(dest), "notes.txt in it is not a file cppr-fab wrote"
    if case == "link layout's link to a link":
        shutil.rmtree(dest)
        os.symlink(victim, out / f".{NAME}@abc")
        os.symlink(f".{NAME}@abc", dest)
        return str(dest), "which is not a folder cppr-fab wrote"
    if case == "hidden folder is a file":
        shutil.rmtree(hidden)
        hidden.write_text("x")
        return str(hidden), "is not a folder"
    if case == "hidden folder is a link":
        shutil.rmtree(hidden)
        os.symlink(victim, hidden)
        return str(hidden), "is a symbolic link"
    if case == "lock is a folder":
        (hidden / f"{NAME}@lock").unlink()
        (hidden / f"{NAME}@lock").mkdir()
        return str(hidden / f"{NAME}@lock"), "is a directory, not cppr-fab's lock file"
    if case == "lock is a link to a file":
        (hidden / f"{NAME}@lock").unlink()
        os.symlink(victim / "secret.txt", hidden / f"{NAME}@lock")
        return str(hidden / f"{NAME}@lock"), "is a symbolic link, not cppr-fab's lock file"
    if case == "lock is a link to nothing yet":  # O_CREAT would make the victim's file
        (hidden / f"{NAME}@lock").unlink()
        os.symlink(victim / "planted.txt", hidden / f"{NAME}@lock")
        return str(hidden / f"{NAME}@lock"), "is a symbolic link, not cppr-fab's lock file"
    if case == "record is a link":
        (hidden / f"{NAME}@record").unlink()
        os.symlink(victim / "secret.txt", hidden / f"{NAME}@record")
        return str(hidden / f"{NAME}@record"), "is a symbolic link, not cppr-fab's record"
    if case == "bad design":
        bad = copy.deepcopy(DESIGN)
        bad["outer_tube"]["od"] = -4.0
        design.write_text(json.dumps(bad))
        return "outer_tube.od", ""
    if case == "infeasible design":
        bad = copy.deepcopy(DESIGN)
        bad["notches"]["rows"][0]["g_outer"] = 40.0  # deeper than the tube
        design.write_text(json.dumps(bad))
        return "g_outer", ""
    raise AssertionError(case)


REFUSED = ["output is a file", "output is a foreign link", "output is a dangling link", "output is a foreign folder",
           "output holds a file the user added", "output holds a link", "output holds a pipe",
           "older output with a stray file", "link layout's link to a link", "hidden folder is a file",
           "hidden folder is a link", "lock is a folder", "lock is a link to a file", "lock is a link to nothing yet",
           "record is a link", "bad design", "infeasible design"]


@pytest.mark.parametrize("case", REFUSED)
def test_a_refused_build_names_why_and_writes_nothing_inside_or_outside_o(case, built, victim, tmp_path, capsys):
    design0, built_out = built
    out, design = tmp_path / "out", tmp_path / "design.json"
    shutil.copytree(built_out, out, symlinks=True)
    shutil.copy(design0, design)
    named, why = _plant(case, out, victim, design)
    before, victim_before = tree(out), tree(victim)
    capsys.readouterr()
    assert main(["build", str(design), "-q", "--no-figures", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert named in err and why in err and "Traceback" not in err, err
    assert tree(out) == before
    assert tree(victim) == victim_before


def test_every_refusal_of_what_is_at_the_output_is_before_anything_is_made(built, victim, tmp_path, capsys):
    """The same refusals where -o holds no earlier build's hidden folder: still nothing made."""
    design0, _ = built
    for k, case in enumerate(["output is a file", "output is a foreign link", "output is a foreign folder"]):
        out = tmp_path / f"out{k}"
        out.mkdir()
        (out / NAME).mkdir()
        (out / ".cppr-fab").mkdir()  # _plant removes the hidden folder the way it finds it
        named, why = _plant(case, out, victim, design0)
        shutil.rmtree(out / ".cppr-fab")
        before = tree(out)
        assert main(["build", str(design0), "-q", "--no-figures", "-o", str(out)]) == 2
        assert named in capsys.readouterr().err
        assert tree(out) == before and ".cppr-fab" not in os.listdir(out)


def _plant_removable(case: str, out, victim) -> None:
    """Links where cppr-fab keeps what it removes: it must remove the link, not what it aims at."""
    hidden = out / ".cppr-fab"
    if case == "staging folder is a link":
        os.symlink(victim, hidden / f"{NAME}@stage-dead")
    elif case == "earlier version is a link":
        os.symlink(victim, hidden / f"{NAME}@old")
    elif case == "temporary record is a link":
        os.symlink(victim / "secret.txt", hidden / f"{NAME}@tmp-0123")
    elif case == "link layout's leftovers are links":
        os.symlink(victim / "secret.txt", out / f".{NAME}@lock")
        os.symlink(victim, out / f".{NAME}@zz_killed")
    elif case == "link layout with a lock that is a link":
        for p in hidden.iterdir():
            p.unlink()
        hidden.rmdir()
        os.rename(out / NAME, out / f".{NAME}@abc")
        os.symlink(f".{NAME}@abc", out / NAME)
        os.symlink(victim / "secret.txt", out / f".{NAME}@lock")
    else:
        raise AssertionError(case)


@pytest.mark.parametrize("case", ["staging folder is a link", "earlier version is a link", "temporary record is a link",
                                  "link layout's leftovers are links", "link layout with a lock that is a link"])
def test_links_among_what_a_build_removes_are_removed_as_links(case, built, victim, tmp_path):
    design, built_out = built
    out = tmp_path / "out"
    shutil.copytree(built_out, out, symlinks=True)
    _plant_removable(case, out, victim)
    victim_before = tree(victim)
    assert main(["build", "--no-step", str(design), "-q", "--no-figures", "-o", str(out)]) in (0, 1)
    assert sorted(os.listdir(out)) == output_entries(out, NAME)  # the links are gone
    assert tree(victim) == victim_before

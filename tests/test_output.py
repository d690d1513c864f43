"""DIR/<name> is a real folder swapped in atomically: what it may be, migration, leftovers, concurrent builds."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading

import pytest

from cppr_fab.app import renames
from cppr_fab.app.cli import main
from cppr_fab.app.output import HIDDEN, StagingFolder, output_folder, write_file_atomic
from helpers import ROOT, output_entries

TABLE1 = ROOT / "templates" / "table1_nitinol.json"
NAME = "table1_nitinol"


def _stage(dest, files: dict[str, bytes]) -> None:
    with StagingFolder(dest) as s:
        for name, data in files.items():
            s.write(name, data)
        s.commit()


def _entries(folder) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


@pytest.fixture(params=["exchange", "two renames"])
def mode(request, monkeypatch):
    """Each protocol test with the platform's atomic exchange and with the two-rename commit of a
    platform that has none (forced here by hiding the C library's call)."""
    if request.param == "two renames":
        monkeypatch.setattr(renames, "_RENAME", None)
    elif renames._RENAME is None:  # pragma: no cover - a C library without renameat2
        pytest.skip("no atomic exchange on this platform")
    return request.param


def test_the_output_is_a_real_folder_and_a_new_build_replaces_it(tmp_path, mode):
    dest = tmp_path / "x"
    _stage(dest, {"a.txt": b"1"})
    assert dest.is_dir() and not dest.is_symlink() and (dest / "a.txt").read_bytes() == b"1"
    first = os.lstat(dest).st_ino
    _stage(dest, {"a.txt": b"2", "b.txt": b"3"})
    assert (dest / "a.txt").read_bytes() == b"2" and _entries(dest) == ["a.txt", "b.txt"]
    assert os.lstat(dest).st_ino != first  # a new folder, not the old one rewritten
    # the earlier version is gone; what remains is the folder and the hidden lock and record
    assert _entries(tmp_path) == [HIDDEN, "x"]
    assert _entries(tmp_path / HIDDEN) == ["x@lock", "x@record"]


def test_a_copy_of_the_output_holds_the_files_not_a_link(tmp_path):
    """The reason for a real folder: ``cp -r`` (and zip tools, shares) copy the files."""
    dest = tmp_path / "out" / "x"
    _stage(dest, {"a.txt": b"1"})
    subprocess.run(["cp", "-r", str(dest), str(tmp_path / "copy")], check=True)
    assert (tmp_path / "copy" / "a.txt").read_bytes() == b"1" and not (tmp_path / "copy").is_symlink()


def test_a_failed_build_leaves_the_earlier_output_untouched(tmp_path, mode):
    dest = tmp_path / "x"
    _stage(dest, {"a.txt": b"1"})
    before = os.lstat(dest).st_ino
    with pytest.raises(RuntimeError), StagingFolder(dest) as s:
        s.write("a.txt", b"half")
        raise RuntimeError("crash while writing")
    assert os.lstat(dest).st_ino == before and (dest / "a.txt").read_bytes() == b"1"
    assert _entries(tmp_path) == [HIDDEN, "x"] and _entries(tmp_path / HIDDEN) == ["x@lock", "x@record"]


def test_a_first_build_that_fails_leaves_no_hidden_folder(tmp_path, mode):
    with pytest.raises(RuntimeError), StagingFolder(tmp_path / "x") as s:
        s.write("a.txt", b"half")
        raise RuntimeError("crash while writing")
    assert _entries(tmp_path) == []


def test_leftovers_of_killed_builds_are_removed_by_the_next_build(tmp_path, mode):
    dest = tmp_path / "x"
    _stage(dest, {"a.txt": b"1"})
    hidden = tmp_path / HIDDEN
    (hidden / "x@stage-deadbeef").mkdir()  # a staging folder of a killed build
    (hidden / "x@stage-deadbeef" / "a.txt").write_bytes(b"half")
    (hidden / "x@old").mkdir()  # an earlier version a killed build had not removed yet
    (hidden / "x@tmp-0123").write_bytes(b"{")  # a record it was writing
    (hidden / "x.y@stage-abc").mkdir()  # design "x.y": not ours to touch
    (tmp_path / ".x@deadbeef").mkdir()  # the link layout's leftovers of this name
    os.symlink(".x@deadbeef", tmp_path / ".x@link-deadbeef")
    (tmp_path / ".x.y@abc").mkdir()
    (tmp_path / "x.y").mkdir()
    _stage(dest, {"a.txt": b"2"})
    assert _entries(hidden) == ["x.y@stage-abc", "x@lock", "x@record"]
    assert _entries(tmp_path) == sorted([".x.y@abc", HIDDEN, "x", "x.y"])


def test_a_commit_cut_between_its_two_renames_is_repaired_by_the_next_build_first(tmp_path, monkeypatch):
    """The fallback's half-done state, as a kill between the renames leaves it: DIR/<name> missing,
    the earlier version at @old. The next build moves it back before it looks at anything."""
    monkeypatch.setattr(renames, "_RENAME", None)
    dest = tmp_path / "x"
    _stage(dest, {"a.txt": b"1"})
    os.rename(dest, tmp_path / HIDDEN / "x@old")
    (tmp_path / HIDDEN / "x@stage-killed").mkdir()
    (tmp_path / HIDDEN / "x@stage-killed" / "a.txt").write_bytes(b"2")
    with StagingFolder(dest) as s:  # repaired on entry, before this build writes anything
        assert (dest / "a.txt").read_bytes() == b"1"
        assert _entries(tmp_path / HIDDEN) == ["x@lock", "x@record", s.path.name]
    assert (dest / "a.txt").read_bytes() == b"1"  # this build did not commit: the repaired version stays


def _as_older_version(dest, layout: str) -> None:
    """Turn the output folder ``dest`` into what an older cppr-fab left: a real folder with no
    record (the oldest layout), or the link layout's link to a hidden version folder beside it with its lock."""
    hidden = dest.parent / HIDDEN
    for p in hidden.iterdir():
        p.unlink()
    hidden.rmdir()
    if layout == "link layout":
        os.rename(dest, dest.parent / f".{dest.name}@abc123")
        os.symlink(f".{dest.name}@abc123", dest)
        (dest.parent / f".{dest.name}@lock").touch()
        (dest.parent / f".{dest.name}@zz9_killed").mkdir()  # a killed build's staging folder there


@pytest.mark.parametrize("layout", ["real folder", "link layout"])
def test_an_older_cppr_fab_output_is_migrated_to_a_real_folder(layout, tmp_path, mode, capsys):
    out = tmp_path / "out"
    assert main(["build", "--no-step", str(TABLE1), "-q", "--no-figures", "-o", str(out)]) == 0
    dest = out / NAME
    _as_older_version(dest, layout)
    assert dest.is_symlink() == (layout == "link layout")
    assert main(["build", "--no-step", str(TABLE1), "-q", "--no-figures", "-o", str(out)]) == 0
    assert not dest.is_symlink() and (dest / "report.json").is_file()
    assert _entries(out) == output_entries(out, NAME)  # the link layout's version folders and lock are gone


@pytest.mark.parametrize("stray", [None, "notes.txt"])
def test_an_older_robot_output_directory_is_replaced_and_one_with_a_stray_file_refused(stray, tmp_path, capsys):
    """A robot's output holds a folder per segment; its report lists them as <segment>/<file>."""
    from helpers import ROBOT_TEMPLATES

    path = ROBOT_TEMPLATES[0]
    name = json.loads(path.read_text())["name"]
    out = tmp_path / "out"
    assert main(["build", "--no-step", str(path), "-q", "--no-figures", "-o", str(out)]) == 0
    dest = out / name
    _as_older_version(dest, "real folder")
    segment = next(p for p in dest.iterdir() if p.is_dir())
    if stray:
        (segment / stray).write_text("mine")
    code = main(["build", "--no-step", str(path), "-q", "--no-figures", "-o", str(out)])
    if stray is None:
        assert code == 0 and (dest / segment.name / "report.json").is_file()
        assert _entries(out) == output_entries(out, name)
    else:
        err = capsys.readouterr().err
        assert code == 2 and f"{segment.name}/{stray} in it is not a file cppr-fab wrote" in err, err
        assert (segment / stray).read_text() == "mine" and _entries(out) == [name]


@pytest.mark.parametrize("given, made", [("missing/../o", "o"), ("a/b/../../o", "o"), ("o/./p/..", "o"),
                                         ("a/../a/o", "a/o")])
def test_only_the_folder_asked_for_is_made(given, made, tmp_path, monkeypatch, capsys):
    """``..`` after a folder that does not exist cancels it: nothing is made only to be left."""
    monkeypatch.chdir(tmp_path)
    assert main(["build", "--no-step", str(TABLE1), "-q", "--no-figures", "-o", given]) == 0
    assert capsys.readouterr().out == f"wrote {os.path.join(made, NAME)}\n"
    top = made.split("/")[0]
    assert _entries(tmp_path) == [top]
    assert (tmp_path / made / NAME / "report.json").is_file()


def test_dot_dot_after_an_existing_link_is_the_kernels(tmp_path):
    """A ``..`` after a link that exists is left for the OS: the parent of the link's target."""
    (tmp_path / "deep" / "er").mkdir(parents=True)
    os.symlink(tmp_path / "deep" / "er", tmp_path / "link")
    got = output_folder(tmp_path / "link" / ".." / "o")
    assert got == tmp_path / "link" / ".." / "o"
    got.mkdir()
    assert (tmp_path / "deep" / "o").is_dir() and not (tmp_path / "o").exists()


def test_write_file_atomic_names_the_path_on_an_io_error(tmp_path):
    target = tmp_path / "file-not-folder"
    target.write_text("")
    with pytest.raises(OSError) as e:
        write_file_atomic(target / "x.json", b"{}")
    assert str(target) in str(e.value.filename)


def test_a_full_disk_names_the_file_and_keeps_the_earlier_output(tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    assert main(["build", "--no-step", str(TABLE1), "-q", "-o", str(out)]) == 0
    before = os.lstat(out / NAME).st_ino
    real = StagingFolder.write

    def full(self, name, data):
        if name == "inner.stl":
            import errno
            raise OSError(errno.ENOSPC, "No space left on device", str(self.path / name))
        return real(self, name, data)

    monkeypatch.setattr(StagingFolder, "write", full)
    assert main(["build", str(TABLE1), "-q", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"No space left on device: {out / NAME / 'inner.stl'}" in err and "Traceback" not in err
    assert os.lstat(out / NAME).st_ino == before
    assert _entries(out) == output_entries(out, NAME)


def test_stdout_to_a_full_device_after_every_file_is_written_is_exit_3_not_2(tmp_path):
    out = tmp_path / "out"
    with open("/dev/full", "w") as full:
        r = subprocess.run([sys.executable, "-m", "cppr_fab", "build", "--no-step", str(TABLE1), "-q", "-o", str(out)],
                           stdout=full, stderr=subprocess.PIPE, text=True)
    assert r.returncode == 3, r.stderr
    assert "could not write to standard output: No space left on device" in r.stderr
    assert "Traceback" not in r.stderr and "Exception ignored" not in r.stderr
    assert (out / NAME / "report.json").is_file()


def test_a_reader_closing_the_pipe_changes_nothing():
    r = subprocess.run(f"{sys.executable} -m cppr_fab check {TABLE1} | head -c 1 > /dev/null; "
                       "echo ${PIPESTATUS[0]}", shell=True, executable="/bin/bash", capture_output=True, text=True)
    assert r.stdout.strip() == "0", r.stderr
    assert "Traceback" not in r.stderr


def test_concurrent_builds_of_one_name_both_succeed_and_leave_one_complete_output(tmp_path):
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "cppr_fab", "build", "--no-step", str(TABLE1), "-q", "-o", str(out)]
    procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(3)]
    results = [p.communicate(timeout=300) + (p.returncode,) for p in procs]
    assert [r[2] for r in results] == [0, 0, 0], [r[1] for r in results]
    dest = out / NAME
    report = json.loads((dest / "report.json").read_text())
    assert sorted(report["files"]) == _entries(dest)
    assert _entries(out) == output_entries(out, NAME)


def test_a_second_build_waits_for_the_lock_instead_of_failing(tmp_path):
    dest = tmp_path / "x"
    _stage(dest, {"a.txt": b"1"})
    done = []
    with StagingFolder(dest) as s:
        t = threading.Thread(target=lambda: (_stage(dest, {"a.txt": b"3"}), done.append(True)))
        t.start()
        t.join(0.5)
        assert not done  # it waits for this build's lock
        s.write("a.txt", b"2")
        s.commit()
    t.join(10)
    assert done and (dest / "a.txt").read_bytes() == b"3"


def test_a_build_waiting_for_a_lock_that_its_maker_removes_takes_the_lock_anew(tmp_path):
    """A first build that does not commit removes the lock and hidden folder it made; one waiting
    on that lock meanwhile must not go on holding a lock nobody else can see."""
    dest = tmp_path / "x"
    done = []
    with pytest.raises(RuntimeError), StagingFolder(dest):
        t = threading.Thread(target=lambda: (_stage(dest, {"a.txt": b"2"}), done.append(True)))
        t.start()
        t.join(0.5)
        assert not done
        raise RuntimeError("the first build fails")
    t.join(10)
    assert done and (dest / "a.txt").read_bytes() == b"2"
    assert _entries(tmp_path / HIDDEN) == ["x@lock", "x@record"]
    with StagingFolder(dest) as s:  # the lock that is there now is the one builds take
        import fcntl

        fd = os.open(tmp_path / HIDDEN / "x@lock", os.O_RDWR)
        with pytest.raises(BlockingIOError):
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        os.close(fd)
        s.commit()


@pytest.mark.parametrize("flagged", [True, False], ids=["C library", "plain renames"])
def test_a_free_name_is_taken_only_when_free(flagged, tmp_path, monkeypatch):
    """``rename(2)`` would silently replace an empty folder at the new name; the first commit must not."""
    if not flagged:
        monkeypatch.setattr(renames, "_RENAME", None)
    (tmp_path / "new").mkdir()
    (tmp_path / "new" / "a.txt").write_text("1")
    (tmp_path / "taken").mkdir()
    fd = os.open(tmp_path, os.O_RDONLY | os.O_DIRECTORY)
    try:
        with pytest.raises(FileExistsError) as e:
            renames.move_to_free_name(fd, "new", fd, "taken", "shown/path")
        assert e.value.filename == "shown/path"
        assert _entries(tmp_path / "taken") == [] and _entries(tmp_path / "new") == ["a.txt"]
        renames.move_to_free_name(fd, "new", fd, "free", "shown/path")
        assert _entries(tmp_path) == ["free", "taken"] and (tmp_path / "free" / "a.txt").read_text() == "1"
    finally:
        os.close(fd)


def test_the_exchange_swaps_a_folder_and_a_link_in_one_step(tmp_path, monkeypatch):
    if renames._RENAME is None:  # pragma: no cover - a C library without renameat2 / renameatx_np
        pytest.skip("no atomic exchange on this platform")
    (tmp_path / "stage").mkdir()
    os.symlink("elsewhere", tmp_path / "out")
    ino = os.lstat(tmp_path / "stage").st_ino
    fd = os.open(tmp_path, os.O_RDONLY | os.O_DIRECTORY)
    try:
        assert renames.exchange(fd, "stage", fd, "out", "out")
    finally:
        os.close(fd)
    assert os.lstat(tmp_path / "out").st_ino == ino and not (tmp_path / "out").is_symlink()
    assert os.readlink(tmp_path / "stage") == "elsewhere"
    monkeypatch.setattr(renames, "_RENAME", None)
    assert renames.exchange(-100, "a", -100, "b", "b") is False  # none here: the caller renames twice

"""Whose is ``DIR/<name>``: the output folder cppr-fab may replace, or something it must keep.

cppr-fab replaces ``DIR/<name>`` only when doing so loses nothing but an earlier output of that
name. It is such an output when it is

- the folder an earlier build committed there: its device and inode are in the record
  ``DIR/.cppr-fab/<name>@record`` (written, under the lock, before and after each commit), and it
  holds nothing the record does not list (a file the user put in it is not replaced unseen);
- a folder whose ``report.json`` is a cppr-fab report of the design ``<name>`` and lists every
  entry (what the oldest cppr-fab wrote, and an output folder copied from elsewhere);
- the link layout of the cppr-fab before this one: a symbolic link to the hidden version folder ``DIR/.<name>@<token>``,
  a real folder beside it (``@`` cannot occur in a design name).

Anything else there (a regular file, another link, another folder) is refused by
:func:`refusal` naming it, and kept. Nothing here writes; every path is looked at with ``lstat``,
and no link is followed.
"""

from __future__ import annotations

import errno
import json
import os
import re
import stat
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

#: the most entries an output folder is walked for (a robot of the schema's largest size writes
#: a few hundred); past it the folder is not recognised as an output
MAX_ENTRIES = 20_000
#: the largest record or report.json read (a robot's report of the largest design is a few MB)
MAX_BYTES = 64 * 1024 * 1024


@dataclass(frozen=True)
class Folder:
    """One folder an output's record knows: its identity and entries (``"a.stl"``, ``"seg1/"``)."""

    device: int
    inode: int
    entries: frozenset[str]

    def to_json(self) -> dict:
        return {"device": self.device, "inode": self.inode, "entries": sorted(self.entries)}


@dataclass(frozen=True)
class Current:
    """What ``DIR/<name>`` is now: ``kind`` "none" (nothing), "folder" (an output folder; ``known``:
    its record entry, when it has one) or "link" (the link layout's link, to ``target``)."""

    kind: str
    known: Folder | None = None
    target: str | None = None


def refusal(path: Path, why: str) -> FileExistsError:
    """The error for something at ``path`` cppr-fab will not replace or use (exit 2, named)."""
    return FileExistsError(errno.EEXIST, why, str(path))


def open_nofollow(name: str, dir_fd: int, flags: int = os.O_RDONLY) -> int:
    """``os.open`` that fails (ELOOP) on a symbolic link instead of following it."""
    return os.open(name, flags | os.O_NOFOLLOW | os.O_CLOEXEC, 0o666, dir_fd=dir_fd)


def read_bounded(fd: int) -> bytes | None:
    """The file behind ``fd`` (closed after), or None when it is not a regular file or too large."""
    with os.fdopen(fd, "rb") as f:
        st = os.fstat(f.fileno())
        if not stat.S_ISREG(st.st_mode) or st.st_size > MAX_BYTES:
            return None
        return f.read(MAX_BYTES + 1)


def parse_record(data: bytes | None) -> tuple[Folder, ...]:
    """The folders a record lists (none for a record that is missing or not one cppr-fab wrote)."""
    try:
        folders = json.loads(data)["folders"] if data else []
        return tuple(Folder(int(f["device"]), int(f["inode"]), frozenset(str(e) for e in f["entries"]))
                     for f in folders)
    except (ValueError, TypeError, KeyError):
        return ()


def record_bytes(folders) -> bytes:
    return (json.dumps({"format": 1, "folders": [f.to_json() for f in folders]}, indent=1) + "\n").encode()


def walk(folder: Path) -> tuple[frozenset[str], str | None]:
    """Every entry under ``folder`` (folders with a trailing ``/``), and the first that no output
    can hold (a link, a device, a pipe; or too many entries), as the reason, else None."""
    found: set[str] = set()
    todo = [("", folder)]
    while todo:
        rel, path = todo.pop()
        with os.scandir(path) as it:
            for e in it:
                name = f"{rel}{e.name}"
                if e.is_symlink():
                    return frozenset(found), f"{name} in it is a symbolic link"
                if e.is_dir(follow_symlinks=False):
                    found.add(name + "/")
                    todo.append((name + "/", Path(e.path)))
                elif e.is_file(follow_symlinks=False):
                    found.add(name)
                else:
                    return frozenset(found), f"{name} in it is not a regular file"
                if len(found) > MAX_ENTRIES:
                    return frozenset(found), f"it holds more than {MAX_ENTRIES} entries"
    return frozenset(found), None


def folder_of(path: Path) -> Folder:
    """``path``'s identity and entries, as a record keeps them (a folder cppr-fab just wrote)."""
    st = os.lstat(path)
    return Folder(st.st_dev, st.st_ino, walk(path)[0])


def _report_lists_everything(folder: Path, name: str, entries: frozenset[str]) -> str | None:
    """Why ``folder`` is not an output an older cppr-fab wrote (None when it is): its report.json
    is a report of the design ``name`` listing every file, and the only folders are those holding
    listed files (a robot's segment folders: ``<segment>/<file>``)."""
    if "report.json" not in entries:
        return "no report.json of cppr-fab in it"
    try:
        dfd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
        try:
            data = read_bounded(open_nofollow("report.json", dfd))
        finally:
            os.close(dfd)
        report = json.loads(data) if data is not None else None
    except (OSError, ValueError):
        report = None
    if not isinstance(report, dict) or report.get("name") != name or not isinstance(report.get("files"), list):
        return "its report.json is not a cppr-fab report of this design"
    listed = {f for f in report["files"] if isinstance(f, str)}
    folders = {f"{a}/" for f in listed for a in PurePosixPath(f).parents} - {"./"}
    for e in sorted(entries):
        if e not in listed and e not in folders:
            return f"{e.rstrip('/')} in it is not a file cppr-fab wrote"
    return None


def inspect(dest: Path, known: tuple[Folder, ...]) -> Current:
    """What ``dest`` is, given the folders the record ``known`` lists; :func:`refusal` for what
    cppr-fab must not replace."""
    try:
        st = os.lstat(dest)
    except FileNotFoundError:
        return Current("none")
    if stat.S_ISLNK(st.st_mode):
        target = os.readlink(dest)
        if re.fullmatch(re.escape(f".{dest.name}@") + r"[A-Za-z0-9_]+", target):
            try:
                if stat.S_ISDIR(os.lstat(dest.parent / target).st_mode):
                    return Current("link", target=target)
            except FileNotFoundError:
                pass
            raise refusal(dest, f"is a symbolic link to {target}, which is not a folder cppr-fab wrote; "
                          "cppr-fab replaces only an output folder it wrote (move it away or choose another -o)")
        raise refusal(dest, f"is a symbolic link to {target} that cppr-fab did not make; cppr-fab replaces "
                      "only an output folder it wrote (move it away or choose another -o)")
    if not stat.S_ISDIR(st.st_mode):
        raise refusal(dest, "is a file, not an output folder; cppr-fab replaces only an output folder it "
                      "wrote (move it away or choose another -o)")
    entries, odd = walk(dest)
    why = odd
    if odd is None:
        for f in known:
            if (f.device, f.inode) == (st.st_dev, st.st_ino):
                extra = sorted(entries - f.entries)
                if not extra:
                    return Current("folder", known=f)
                why = f"{extra[0].rstrip('/')} in it is not a file cppr-fab wrote"
                break
        else:
            why = _report_lists_everything(dest, dest.name, entries)
            if why is None:
                return Current("folder")
    raise refusal(dest, f"is a directory cppr-fab did not write ({why}); cppr-fab replaces only an output "
                  "folder it wrote (move it away or choose another -o)")

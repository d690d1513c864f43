"""Atomic outputs: a reader, a crash (even ``kill -9``) or a concurrent build never sees a half-written result.

A single file (:func:`write_file_atomic`) is written to a temporary sibling and renamed into place.

A build folder (:class:`StagingFolder`) is a symbolic link ``DIR/<name>`` to a hidden version
folder ``DIR/.<name>@<token>`` (``@`` cannot occur in a design name, so one design's entries never
match another's). A build

1. takes ``DIR/.<name>@lock`` (``flock``; the OS releases it when the process dies, however), so
   concurrent builds of one name write one after the other and both succeed;
2. removes what killed builds left behind: every ``DIR/.<name>@*`` except the lock and the
   version ``DIR/<name>`` points at;
3. writes every file into a new version folder;
4. makes a new link ``DIR/.<name>@link-<token>`` to it and renames that over ``DIR/<name>``:
   one ``rename(2)``, atomic, so at every instant ``DIR/<name>`` is the earlier complete folder or
   the new complete one;
5. removes the earlier version.

``DIR/<name>`` as a regular file, as a symbolic link that is not ours, or as a directory cppr-fab
did not write is refused (FileExistsError naming it) before anything is written. A real directory
that an older cppr-fab wrote (its report.json names the design and lists every entry in it) is
replaced by the link in one atomic exchange (Linux ``renameat2(RENAME_EXCHANGE)``); where the
platform has no atomic exchange it is refused too, with what to do.

An OSError while building (a full disk, a folder one may not write) names the place under
``DIR/<name>`` the user asked for, e.g. ``DIR/<name>/seg1/outer.stl``, never the hidden version
folder, with the OS's reason; the new folder is removed and the earlier output stays.

The guarantee covers crashes of the process; files are not fsynced, so a power cut may still lose
the newest build (the file system then keeps the earlier link or the new one, not a mix).

:func:`checkpoint` is called at each step with the step's name; it does nothing. Tests replace it
(in a subprocess) to kill the build at that exact point.
"""

from __future__ import annotations

import errno
import json
import os
import re
import shutil
import tempfile
from pathlib import Path, PurePosixPath


def checkpoint(stage: str) -> None:
    """A named point in the commit sequence; inert (the crash tests replace it)."""


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_file_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` via a temporary file in the same folder and a rename."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the file ordinary permissions
        os.replace(tmp, path)
    except OSError as e:
        Path(tmp).unlink(missing_ok=True)
        raise OSError(e.errno, e.strerror, str(path)) from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _refuse(dest: Path, why: str) -> FileExistsError:
    return FileExistsError(errno.EEXIST, f"{why}; cppr-fab replaces only the output link it made "
                           "(move it away or choose another -o)", str(dest))


class StagingFolder:
    """A new version folder beside ``dest`` that ``dest`` is switched to on :meth:`commit`.

    Use as a context manager: leaving the block by an exception removes the new folder and
    leaves ``dest`` as it was. The lock on ``dest``'s name is held until the block ends.
    """

    def __init__(self, dest: Path):
        self.dest = dest
        self.prefix = f".{dest.name}@"
        dest.parent.mkdir(parents=True, exist_ok=True)
        try:
            self._lock = _lock(dest.parent / f"{self.prefix}lock")
        except OSError as e:  # an -o folder we may not write: name DIR/<name>, not the lock file
            raise self._public(e) from None
        try:
            self._current = self._inspect()
            self._clean()
            self.path = Path(tempfile.mkdtemp(prefix=self.prefix, dir=dest.parent))
            os.chmod(self.path, 0o777 & ~_umask())  # mkdtemp makes 0700
            checkpoint("staging created")
        except BaseException as e:
            os.close(self._lock)
            if isinstance(e, OSError):
                raise self._public(e) from None
            raise

    # ------------------------------------------------------------------ what is there now

    def _ours(self, target: str) -> bool:
        return re.fullmatch(re.escape(self.prefix) + r"[A-Za-z0-9_]+", target) is not None

    def _inspect(self) -> str | None:
        """The version folder ``dest`` links to (None: nothing, or an older cppr-fab's folder)."""
        d = self.dest
        if d.is_symlink():
            target = os.readlink(d)
            if not self._ours(target):
                raise _refuse(d, f"is a symbolic link to {target} that cppr-fab did not make")
            return target
        if not d.exists():
            return None
        if not d.is_dir():
            raise _refuse(d, "is a file, not an output folder")
        stray = _legacy_strays(d)
        if stray is not None:
            raise _refuse(d, f"is a directory cppr-fab did not write ({stray})")
        self.legacy = True
        return None

    legacy = False

    def _clean(self) -> None:
        """Remove what killed builds of this name left: staging folders, links, earlier versions."""
        keep = {f"{self.prefix}lock", self._current}
        for entry in self.dest.parent.iterdir():
            if entry.name.startswith(self.prefix) and entry.name not in keep:
                _remove(entry)

    # ------------------------------------------------------------------ writing and committing

    def write(self, name: str, data: bytes) -> Path:
        """Write ``self.path / name``; an OSError names ``dest / name`` (see :meth:`__exit__`)."""
        p = self.path / name
        _write(p, data)
        checkpoint(f"wrote {name}")
        return p

    def commit(self) -> None:
        """Switch ``dest`` to the new folder atomically, then remove the earlier version."""
        checkpoint("staged")
        link = self.dest.parent / f"{self.prefix}link-{self.path.name[len(self.prefix):]}"
        os.symlink(self.path.name, link)
        checkpoint("link made")
        if self.legacy:
            _exchange(link, self.dest)  # dest is now the link; ``link`` holds the older folder
            checkpoint("committed")
            shutil.rmtree(link, ignore_errors=True)
        else:
            os.replace(link, self.dest)
            checkpoint("committed")
            if self._current is not None:
                _remove(self.dest.parent / self._current)
        self.path = self.dest.parent / os.readlink(self.dest)
        self._committed = True

    _committed = False

    def __enter__(self) -> "StagingFolder":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        """Remove the new folder unless committed, release the lock, and turn an OSError that left
        the block (a full disk, a permission) into one naming what the user asked for."""
        try:
            if not self._committed:
                shutil.rmtree(self.path, ignore_errors=True)
        finally:
            os.close(self._lock)
        if isinstance(exc, OSError):
            public = self._public(exc)
            if public is not exc:
                raise public from None

    # ------------------------------------------------------------------ errors as the user sees them

    def _shown(self, name):
        """``name`` as the user knows it: a path among this output's hidden entries (version
        folder, link, lock: ``DIR/.<name>@…``) becomes the same place under ``DIR/<name>``."""
        if not isinstance(name, (str, os.PathLike)) or not isinstance(os.fspath(name), str):
            return name
        rel = Path(os.path.relpath(os.path.abspath(name), os.path.abspath(self.dest.parent)))
        if not rel.parts or not rel.parts[0].startswith(self.prefix):
            return name
        return str(self.dest.joinpath(*rel.parts[1:]))

    def _public(self, e: OSError) -> OSError:
        """``e`` with its paths :meth:`_shown`; one that names no file (a full disk on ``write(2)``)
        is of the output folder being written. The OS's reason and the exception type are kept."""
        if e.errno is None:
            return e
        first = getattr(self, "path", self.dest) if e.filename is None else e.filename
        names = (self._shown(first), self._shown(e.filename2))
        if names == (e.filename, e.filename2):
            return e
        return OSError(e.errno, e.strerror, names[0], None, names[1])


class PlainFolder:
    """A new folder written in place, with :class:`StagingFolder`'s interface (``path``, ``write``,
    ``commit``): a robot's segment folders inside the robot's own staging folder, which alone makes
    the whole output appear at once (no link, version folder or lock of their own)."""

    def __init__(self, dest: Path):
        self.dest = self.path = dest
        dest.mkdir()

    def __enter__(self) -> "PlainFolder":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        pass  # the enclosing staging folder removes everything if the build fails

    def write(self, name: str, data: bytes) -> Path:
        """Write ``self.path / name``; an OSError names that file (the enclosing staging folder
        turns it into the same file under the robot's DIR/<name>)."""
        p = self.path / name
        _write(p, data)
        checkpoint(f"wrote {self.dest.name}/{name}")
        return p

    def commit(self) -> None:
        pass


def _write(path: Path, data: bytes) -> None:
    """``path.write_bytes(data)`` whose OSError always names ``path`` (a full disk, reported by
    ``write(2)`` or ``close(2)``, comes without a file name)."""
    try:
        path.write_bytes(data)
    except OSError as e:
        if e.filename is not None or e.errno is None:
            raise
        raise OSError(e.errno, e.strerror, str(path)) from None


def _lock(path: Path) -> int:
    """An open descriptor holding an exclusive lock on ``path`` (waits for another build)."""
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock, builds of one name must not overlap
        return fd
    fcntl.flock(fd, fcntl.LOCK_EX)
    return fd


def _remove(entry: Path) -> None:
    if entry.is_dir() and not entry.is_symlink():
        shutil.rmtree(entry, ignore_errors=True)
    else:
        entry.unlink(missing_ok=True)


def _legacy_strays(folder: Path) -> str | None:
    """Why ``folder`` is not an older cppr-fab's output (None when it is).

    It is when its report.json is a report of the design ``folder.name`` and every entry is a
    regular file that report lists, or a folder holding only such files (a robot's segment
    folders: its report lists ``<segment>/<file>``), so replacing the folder loses nothing but
    that output.
    """
    try:
        report = json.loads((folder / "report.json").read_text("utf-8"))
    except (OSError, ValueError):
        return "no report.json of cppr-fab in it"
    if not isinstance(report, dict) or report.get("name") != folder.name or not isinstance(report.get("files"), list):
        return "its report.json is not a cppr-fab report of this design"
    listed = {f for f in report["files"] if isinstance(f, str)}
    folders = {str(a) for f in listed for a in PurePosixPath(f).parents} - {"."}
    for entry in sorted(folder.rglob("*")):
        rel = entry.relative_to(folder).as_posix()
        if entry.is_symlink() or not (rel in listed and entry.is_file() or rel in folders and entry.is_dir()):
            return f"{rel} in it is not a file cppr-fab wrote"
    return None


def _exchange(a: Path, b: Path) -> None:
    """Swap two paths atomically (Linux renameat2 RENAME_EXCHANGE), or refuse ``b``."""
    import ctypes

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        renameat2 = None
    at_fdcwd, rename_exchange = -100, 2
    if renameat2 is not None and renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return
    os.unlink(a)
    raise _refuse(b, "is a directory an older cppr-fab wrote, and this platform cannot swap it for the new "
                  "output link atomically")

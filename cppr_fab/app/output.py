"""Atomic outputs: a reader, a crash (even ``kill -9``), an interrupt or a concurrent build never
sees a half-written result, and a refused build writes nothing.

A single file (:func:`cppr_fab.app.output_paths.write_file_atomic`) is written to a temporary
sibling and renamed into place.

A build folder (:class:`StagingFolder`) ``DIR/<name>`` is a real folder (copy it, zip it, share it).
cppr-fab's own files live in one hidden folder ``DIR/.cppr-fab/``: per name a lock
``<name>@lock``, a record ``<name>@record`` of the folder committed (see
:mod:`cppr_fab.app.output_owner`) and, while a build runs, its staging folder
``<name>@stage-<token>`` (``@`` cannot occur in a design name). A build (docs/output.md says it for users)

1. looks, writing nothing, at ``DIR/<name>`` (:mod:`cppr_fab.app.output_owner`), the hidden
   folder, lock and record (no link, the right types), and refuses (FileExistsError naming it);
2. makes ``DIR`` and ``DIR/.cppr-fab`` as needed and takes the lock (``flock``, ``O_NOFOLLOW``),
   so concurrent builds of one name write one after the other and all succeed;
3. repairs what a killed build left and looks again, under the lock;
4. writes every file into a new staging folder;
5. commits with SIGINT and SIGTERM held (:func:`cppr_fab.app.signals.held`): records the new
   folder, swaps it with ``DIR/<name>`` in one atomic exchange (:mod:`cppr_fab.app.renames`; a
   first build moves it to the free name), removes the earlier version, records the new alone.

Where there is no atomic exchange the commit is two renames (``DIR/<name>`` to
``DIR/.cppr-fab/<name>@old``, the staging folder to ``DIR/<name>``); a build killed between them
leaves ``DIR/<name>`` missing, and the next build of the name moves ``@old`` back first. Whether a
build committed is read from the file system (is ``DIR/<name>`` the staging folder's inode?), never
from a flag, so an exception anywhere leaves one complete version. A build that does not commit
removes its staging folder, and the lock and hidden folder if it made them. An OSError names the
place under ``DIR/<name>`` the user asked for, never the staging folder. Files are not fsynced: a
power cut may lose the newest build (the file system keeps one of the two folders, not a mix).

:func:`checkpoint` is called at each step with the step's name; it does nothing. Tests replace it
to kill or interrupt the build at that exact point.
"""

from __future__ import annotations

import errno
import os
import secrets
import shutil
import stat
from pathlib import Path

from cppr_fab.app import output_owner as owner
from cppr_fab.app import renames
from cppr_fab.app.output_paths import output_folder, write_file_atomic
from cppr_fab.app.signals import held

__all__ = ["HIDDEN", "PlainFolder", "StagingFolder", "checkpoint", "output_folder", "write_file_atomic"]

HIDDEN = ".cppr-fab"
#: errors that mean "the output folder cannot be written": named as DIR/<name>, not the lock
_CANNOT_WRITE = {errno.EACCES, errno.EPERM, errno.EROFS, errno.ENOSPC, errno.EDQUOT}
#: how often a build opens the lock anew when it was removed or replaced while the build waited
#: (each time another build that made it gave up); past that something keeps replacing it
_LOCK_TRIES = 100


def checkpoint(stage: str) -> None:
    """A named point in the commit sequence; inert (the crash and interrupt tests replace it)."""


def _same(a: os.stat_result, b: os.stat_result) -> bool:
    return (a.st_dev, a.st_ino) == (b.st_dev, b.st_ino)


def _lstat_at(name: str, dir_fd: int) -> os.stat_result | None:
    try:
        return os.stat(name, dir_fd=dir_fd, follow_symlinks=False)
    except FileNotFoundError:
        return None


class StagingFolder:
    """A new staging folder that becomes ``dest`` on :meth:`commit` (module docstring).

    Use as a context manager: leaving the block without a commit removes the new folder and
    leaves ``dest`` as it was. The lock on ``dest``'s name is held until the block ends.
    """

    def __init__(self, dest: Path):
        self.out = output_folder(dest.parent)
        self.dest, self.name = self.out / dest.name, dest.name
        self.hidden = self.out / HIDDEN
        self._lock_name, self._record_name = f"{self.name}@lock", f"{self.name}@record"
        self._dfd = self._hfd = self._lock = None
        self._made_hidden = self._made_lock = False
        self._record_before: bytes | None = None
        self._new = None  # (device, inode) of the staging folder once recorded
        self._stage = None
        self._final: bool | None = None  # whether it committed, as found when the lock was released
        self._look()  # step 1: refuse before anything is written
        try:
            self.out.mkdir(parents=True, exist_ok=True)
            self._dfd = os.open(self.out, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
            self._take_lock()
            self._repair()
            self._current = owner.inspect(self.dest, self._known())
            self._clean_hidden(keep_old=False)
            self._stage = self._make_stage()
            checkpoint("staging created")
        except BaseException as e:
            with held():
                if self._stage is not None:
                    _remove(self.hidden / self._stage)
                self._release()
            if isinstance(e, OSError):
                raise self._public(e) from None
            raise

    @property
    def path(self) -> Path:
        """Where the files are written: the staging folder, and ``dest`` once committed."""
        committed = self._committed() if self._final is None else self._final
        return self.dest if committed else self.hidden / self._stage

    # ------------------------------------------------------------------ the hidden folder and lock

    def _open_hidden(self, dfd: int) -> int | None:
        """A descriptor of ``DIR/.cppr-fab`` (None: not there); refused if it is a link or no folder."""
        try:
            return os.open(HIDDEN, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW | os.O_CLOEXEC, dir_fd=dfd)
        except FileNotFoundError:
            return None
        except OSError as e:
            if e.errno in (errno.ELOOP, errno.ENOTDIR):
                kind = "a symbolic link" if e.errno == errno.ELOOP or os.path.islink(self.hidden) else "not a folder"
                raise owner.refusal(self.hidden, f"is {kind}; cppr-fab keeps its locks and staging folders in a "
                                    "real folder there and follows no link (remove it)") from None
            raise

    def _check_entry(self, hfd: int, name: str) -> None:
        """Refuse a lock or record that is a link or not a regular file, naming it."""
        st = _lstat_at(name, hfd)
        if st is None or stat.S_ISREG(st.st_mode):
            return
        kind = ("a symbolic link" if stat.S_ISLNK(st.st_mode) else
                "a directory" if stat.S_ISDIR(st.st_mode) else "not a regular file")
        what = "lock file" if name == self._lock_name else "record"
        raise owner.refusal(self.hidden / name, f"is {kind}, not cppr-fab's {what}; cppr-fab follows no link "
                            "there (remove it)")

    def _look(self) -> None:
        """Step 1, read-only: refuse what cppr-fab must not replace or use."""
        try:
            dfd = os.open(self.out, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
        except OSError:
            return  # no DIR yet (or none we may read): nothing to refuse, and making it will say why
        try:
            hfd = self._open_hidden(dfd)
            known = ()
            if hfd is not None:
                try:
                    self._check_entry(hfd, self._lock_name)
                    self._check_entry(hfd, self._record_name)
                    known = owner.parse_record(self._read_record(hfd))
                finally:
                    os.close(hfd)
            before = _lstat_at(self.name, dfd)
            try:
                owner.inspect(self.dest, known)
            except FileExistsError:
                after = _lstat_at(self.name, dfd)
                if before is not None and after is not None and _same(before, after):
                    raise
                # DIR/<name> changed while it was read (another build committed): judged under the lock
        finally:
            os.close(dfd)

    def _take_lock(self) -> None:
        """Step 2: make the hidden folder and the lock as needed, and hold the lock.

        A lock file that was removed or replaced while this build waited for it (a build that did
        not commit removes the lock it made) is not the lock any more: open the path again."""
        import fcntl

        for _ in range(_LOCK_TRIES):
            try:
                os.mkdir(HIDDEN, 0o777, dir_fd=self._dfd)
                self._made_hidden = True
            except FileExistsError:
                pass
            except OSError as e:
                raise self._cannot(e) from None
            self._hfd = self._open_hidden(self._dfd)
            if self._hfd is None:
                continue  # removed again by a build that made it and did not commit
            flags = os.O_RDWR | os.O_NONBLOCK
            try:
                self._lock = owner.open_nofollow(self._lock_name, self._hfd, flags | os.O_CREAT | os.O_EXCL)
                self._made_lock = True
            except FileExistsError:
                self._made_lock = False
                try:
                    self._lock = owner.open_nofollow(self._lock_name, self._hfd, flags)
                except FileNotFoundError:
                    self._close_hidden()
                    continue
                except OSError as e:
                    if e.errno in (errno.ELOOP, errno.EISDIR):
                        self._check_entry(self._hfd, self._lock_name)
                    raise self._cannot(e) from None
            except OSError as e:
                raise self._cannot(e) from None
            if not stat.S_ISREG(os.fstat(self._lock).st_mode):
                self._check_entry(self._hfd, self._lock_name)
            fcntl.flock(self._lock, fcntl.LOCK_EX)
            lock_now, hidden_now = _lstat_at(self._lock_name, self._hfd), _lstat_at(HIDDEN, self._dfd)
            if (lock_now is not None and hidden_now is not None and _same(lock_now, os.fstat(self._lock))
                    and _same(hidden_now, os.fstat(self._hfd))):
                return
            self._close_hidden()
        raise owner.refusal(self.hidden / self._lock_name, f"changed each of {_LOCK_TRIES} times this build took "
                            "it; cppr-fab uses a lock file only while it stays in place (remove it)")

    def _cannot(self, e: OSError) -> OSError:
        """A refused lock or hidden folder: the output cannot be written there, so name it."""
        if e.errno in _CANNOT_WRITE:
            return OSError(e.errno, e.strerror, str(self.dest))
        return e

    def _close_hidden(self) -> None:
        for attr in ("_lock", "_hfd"):
            fd = getattr(self, attr)
            if fd is not None:
                os.close(fd)
                setattr(self, attr, None)

    # ------------------------------------------------------------------ the record

    def _read_record(self, hfd: int) -> bytes | None:
        try:
            return owner.read_bounded(owner.open_nofollow(self._record_name, hfd))
        except FileNotFoundError:
            return None
        except OSError as e:
            if e.errno == errno.ELOOP:
                self._check_entry(hfd, self._record_name)
            raise

    def _known(self) -> tuple[owner.Folder, ...]:
        self._check_entry(self._hfd, self._record_name)
        self._record_before = self._read_record(self._hfd)
        return owner.parse_record(self._record_before)

    def _write_record(self, data: bytes | None) -> None:
        """Replace the record (temporary file and rename; None removes it)."""
        if data is None:
            try:
                os.unlink(self._record_name, dir_fd=self._hfd)
            except FileNotFoundError:
                pass
            return
        tmp = f"{self.name}@tmp-{secrets.token_hex(6)}"
        fd = owner.open_nofollow(tmp, self._hfd, os.O_WRONLY | os.O_CREAT | os.O_EXCL)
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(data)
            os.replace(tmp, self._record_name, src_dir_fd=self._hfd, dst_dir_fd=self._hfd)
        except BaseException:
            os.unlink(tmp, dir_fd=self._hfd)
            raise

    # ------------------------------------------------------------------ repair and leftovers

    def _repair(self) -> None:
        """Step 3: a two-rename commit killed between its renames left ``DIR/<name>`` missing and
        the earlier version at ``@old``: move it back."""
        if _lstat_at(f"{self.name}@old", self._hfd) is not None and _lstat_at(self.name, self._dfd) is None:
            renames.move_to_free_name(self._hfd, f"{self.name}@old", self._dfd, self.name, str(self.dest))

    def _clean_hidden(self, keep_old: bool) -> None:
        """Remove what earlier builds of this name left in the hidden folder: staging folders,
        the earlier version (``@old``), temporary records; never the lock or the record."""
        keep = {self._lock_name, self._record_name} | ({f"{self.name}@old"} if keep_old else set())
        for entry in os.listdir(self._hfd):
            if entry.startswith(f"{self.name}@") and entry not in keep:
                _remove(self.hidden / entry)

    def _make_stage(self) -> str:
        while True:
            name = f"{self.name}@stage-{secrets.token_hex(6)}"
            try:
                os.mkdir(name, 0o777, dir_fd=self._hfd)
                return name
            except FileExistsError:
                continue

    # ------------------------------------------------------------------ writing and committing

    def write(self, name: str, data: bytes) -> Path:
        """Write ``self.path / name``; an OSError names ``dest / name`` (see :meth:`__exit__`)."""
        p = self.path / name
        _write(p, data)
        checkpoint(f"wrote {name}")
        return p

    def _committed(self) -> bool:
        """Whether ``dest`` is the new folder now: read from the file system, not remembered."""
        if self._new is None:
            return False
        st = _lstat_at(self.name, self._dfd)
        return st is not None and (st.st_dev, st.st_ino) == self._new

    def commit(self) -> None:
        """Step 5: make the new folder ``dest`` in one step that no signal splits, then tidy up."""
        checkpoint("staged")
        with held():
            new = owner.folder_of(self.hidden / self._stage)
            known = self._current.known
            self._write_record(owner.record_bytes([*([known] if known else []), new]))
            self._new = (new.device, new.inode)
            checkpoint("recorded")
            shown = str(self.dest)
            if self._current.kind == "none":
                renames.move_to_free_name(self._hfd, self._stage, self._dfd, self.name, shown)
            elif not renames.exchange(self._hfd, self._stage, self._dfd, self.name, shown):
                os.rename(self.name, f"{self.name}@old", src_dir_fd=self._dfd, dst_dir_fd=self._hfd)
                checkpoint("moved aside")
                os.rename(self._stage, self.name, src_dir_fd=self._hfd, dst_dir_fd=self._dfd)
            checkpoint("committed")
            self._finish(new)

    def _finish(self, new: owner.Folder) -> None:
        """After the commit: remove the earlier version (now in the hidden folder), the older
        link layout of this name (``DIR/.<name>@*``), and record the new folder alone. Best
        effort: what is left is removed by the next build, and the commit stands either way."""
        try:
            self._clean_hidden(keep_old=False)
            legacy = f".{self.name}@"
            for entry in os.listdir(self._dfd):
                if entry.startswith(legacy):
                    _remove(self.out / entry)
            self._write_record(owner.record_bytes([new]))
        except OSError:
            pass
        checkpoint("cleaned up")

    def __enter__(self) -> "StagingFolder":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        """Settle from the file system (committed: finish the bookkeeping; not: put the earlier
        version back if it was moved aside, remove the new folder, the record's new entry, and the
        lock and hidden folder if this build made them), release the lock, and turn an OSError
        that left the block (a full disk, a permission) into one naming what the user asked for."""
        with held():
            try:
                if self._committed():
                    if exc is not None:
                        self._finish(owner.folder_of(self.dest))
                else:
                    self._repair()
                    _remove(self.hidden / self._stage)
                    if self._new is not None:
                        self._write_record(self._record_before)
            finally:
                self._release()
        if isinstance(exc, OSError):
            public = self._public(exc)
            if public is not exc:
                raise public from None

    def _release(self) -> None:
        """Release the lock; without a commit, remove the lock and hidden folder this build made
        (the lock first, while held: a build waiting for it then finds it gone and opens anew)."""
        committed = self._final = self._dfd is not None and self._committed()
        try:
            if self._lock is not None and self._made_lock and not committed:
                try:
                    os.unlink(self._lock_name, dir_fd=self._hfd)
                except OSError:
                    pass
            if self._made_hidden and not committed and self._dfd is not None:
                try:
                    os.rmdir(HIDDEN, dir_fd=self._dfd)
                except OSError:
                    pass  # not empty: another name's lock or a build of this one waiting
        finally:
            self._close_hidden()
            if self._dfd is not None:
                os.close(self._dfd)
                self._dfd = None

    # ------------------------------------------------------------------ errors as the user sees them

    def _shown(self, name):
        """``name`` as the user knows it: a path in the staging folder becomes the same place
        under ``DIR/<name>``."""
        if not isinstance(name, (str, os.PathLike)) or not isinstance(os.fspath(name), str):
            return name
        rel = Path(os.path.relpath(os.path.abspath(name), os.path.abspath(self.hidden)))
        if not rel.parts or not rel.parts[0].startswith(f"{self.name}@stage-"):
            return name
        return str(self.dest.joinpath(*rel.parts[1:]))

    def _public(self, e: OSError) -> OSError:
        """``e`` with its paths :meth:`_shown`; one that names no file (a full disk on ``write(2)``)
        is of the output folder being written. The OS's reason and the exception type are kept."""
        if e.errno is None:
            return e
        first = self.dest if e.filename is None else e.filename
        names = (self._shown(first), self._shown(e.filename2))
        if names == (e.filename, e.filename2):
            return e
        return OSError(e.errno, e.strerror, names[0], None, names[1])


class PlainFolder:
    """A new folder written in place, with :class:`StagingFolder`'s interface (``path``, ``write``,
    ``commit``): a robot's segment folders inside the robot's own staging folder, which alone makes
    the whole output appear at once (no lock or staging folder of their own)."""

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


def _remove(entry: Path) -> None:
    """Remove a file, link or folder (a link is removed, never followed)."""
    try:
        st = os.lstat(entry)
    except FileNotFoundError:
        return
    if stat.S_ISDIR(st.st_mode):
        shutil.rmtree(entry, ignore_errors=True)
    else:
        try:
            entry.unlink()
        except FileNotFoundError:
            pass

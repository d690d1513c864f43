"""Where outputs go: the ``-o`` folder as it is made, and a single file written atomically."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def output_folder(path: Path) -> Path:
    """``path`` as the folder to make: a ``..`` after a component that does not exist cancels it
    (``missing/../o`` is ``o``), so making the folder makes only the folder asked for.

    Components that exist stay as written for the OS to resolve (``link/..`` is the parent of the
    link's target, as the kernel reads it, not the folder holding the link); only those that do not
    exist, which cannot be links, are normalised by their text."""
    base = Path(path.anchor)
    kept: list[str] = []
    pending: list[str] = []  # components that do not exist yet
    for part in path.parts[1 if path.anchor else 0:]:
        if pending:
            pending.pop() if part == ".." else pending.append(part)
        elif part == ".." or os.path.lexists(base.joinpath(*kept, part)):
            kept.append(part)
        else:
            pending.append(part)
    return base.joinpath(*kept, *pending)


def write_file_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` via a temporary file in the same folder and a rename."""
    path = output_folder(path.parent) / path.name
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

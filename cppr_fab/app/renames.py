"""The two renames an output commit needs beyond ``rename(2)``: swap two names, and move to a free name.

Both take directory descriptors and names in them (``renameat``'s form), so a path is looked up
once, in the folder that was checked. Each answers False where the platform or the file system
cannot do it (no such call in the C library, or the kernel or file system refuses the flag), and
the caller then commits with plain renames; any other failure is an ``OSError`` naming ``dst``.

- Linux (glibc 2.28 or later): ``renameat2`` with ``RENAME_EXCHANGE`` / ``RENAME_NOREPLACE``.
- macOS (10.12 or later): ``renameatx_np`` with ``RENAME_SWAP`` / ``RENAME_EXCL``.
"""

from __future__ import annotations

import ctypes
import errno
import os
import sys

#: errno values meaning "this kernel or file system cannot do that rename", not "it failed"
UNSUPPORTED = {errno.ENOSYS, errno.EINVAL, errno.ENOTSUP, errno.EOPNOTSUPP}

if sys.platform == "darwin":  # <sys/stdio.h>
    _NAME, _SWAP, _NOREPLACE = "renameatx_np", 0x2, 0x4
else:  # <linux/fs.h>
    _NAME, _SWAP, _NOREPLACE = "renameat2", 0x2, 0x1


def _call():
    """The C library's flagged rename, or None."""
    try:
        fn = getattr(ctypes.CDLL(None, use_errno=True), _NAME)
    except (OSError, AttributeError):
        return None
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    fn.restype = ctypes.c_int
    return fn


_RENAME = _call()


def _flagged(src_fd: int, src: str, dst_fd: int, dst: str, flags: int, shown: str) -> bool:
    if _RENAME is None:
        return False
    if _RENAME(src_fd, os.fsencode(src), dst_fd, os.fsencode(dst), flags) == 0:
        return True
    code = ctypes.get_errno()
    if code in UNSUPPORTED:
        return False
    raise OSError(code, os.strerror(code), shown)


def exchange(src_fd: int, src: str, dst_fd: int, dst: str, shown: str) -> bool:
    """Swap ``src`` and ``dst`` (both must exist) in one step; False if this cannot be done here.

    ``shown``: the path an error names (what the user knows ``dst`` as)."""
    return _flagged(src_fd, src, dst_fd, dst, _SWAP, shown)


def move_to_free_name(src_fd: int, src: str, dst_fd: int, dst: str, shown: str) -> None:
    """Rename ``src`` to ``dst``, which must not exist (FileExistsError if it does, even as an
    empty folder, which plain ``rename(2)`` would silently replace). Without the flag here the
    absence is checked first and a plain rename follows: the same outcome unless another program
    makes ``dst`` in between."""
    if _flagged(src_fd, src, dst_fd, dst, _NOREPLACE, shown):
        return
    try:
        os.lstat(dst, dir_fd=dst_fd)
    except FileNotFoundError:
        os.rename(src, dst, src_dir_fd=src_fd, dst_dir_fd=dst_fd)
        return
    raise FileExistsError(errno.EEXIST, os.strerror(errno.EEXIST), shown)

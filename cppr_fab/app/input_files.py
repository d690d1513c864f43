"""Opening and decoding the user's input files without trusting them (design, joints, measurement files).

Every input file is opened the same way (:func:`open_regular`): without blocking, then checked to
be a regular file on the open descriptor itself, so a FIFO, a device or a directory given as an
input is refused at once instead of hanging the command (``open`` of a FIFO waits for a writer;
checking the path first and opening it after would leave a window for a swap). Its size is
checked before anything is read.

Text files are UTF-8 with or without a byte-order mark, decoded strictly: a file that is not
(UTF-16, Latin-1, a binary file) is refused naming the file and the first byte offset that is not
UTF-8 (:func:`text_lines`). Lines are read with a length bound so a file of one huge line never
lands in memory whole. Numbers in CSV files are ASCII decimal literals only (:data:`NUMBER`):
``float`` would also take ``1_000``, ``inf``, ``nan``, full-width ``１`` and other Unicode digits,
and ``str.isdigit`` takes ``²``. :class:`Problems` keeps the first :data:`MAX_LISTED` problems of a
file and counts the rest, so a million bad rows give a short message.
"""

from __future__ import annotations

import codecs
import io
import os
import re
import stat
from pathlib import Path
from typing import BinaryIO, Iterator

from cppr_fab.model.errors import DesignError, Problem

__all__ = ["MAX_LISTED", "NUMBER", "Problems", "open_regular", "text_lines"]

#: Problems listed in one message; the rest are counted ("… and 12 345 more").
MAX_LISTED = 20
#: An ASCII decimal number: optional sign, digits with an optional point (or a leading point), an
#: optional exponent. No ``inf``/``nan``, no ``_`` separators, no hexadecimal, no Unicode digits.
NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?", re.ASCII)

_KINDS = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISSOCK, "a socket"),
          (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"))


class Problems:
    """Problems of one input file: the first :data:`MAX_LISTED` kept, every one counted."""

    def __init__(self) -> None:
        self.listed: list[Problem] = []
        self.count = 0

    def add(self, problem: Problem) -> None:
        self.count += 1
        if len(self.listed) < MAX_LISTED:
            self.listed.append(problem)

    def __bool__(self) -> bool:
        return self.count > 0

    def raise_if_any(self, error: type[DesignError]) -> None:
        """Raise ``error`` with the listed problems and the count of the others, if there are any."""
        if self.count:
            raise error(self.listed, more=self.count - len(self.listed))


def open_regular(path: Path, what: str, max_bytes: int, error: type[DesignError] = DesignError,
                 limit_note: str = "") -> BinaryIO:
    """``path`` opened for binary reading, or ``error`` naming it when it is not a regular file or is
    larger than ``max_bytes``. OSError (no such file, no permission) propagates.

    ``what`` names the file in messages ("joints file"); ``limit_note`` says why the limit is what
    it is.
    """
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            kind = next((name for test, name in _KINDS if test(st.st_mode)), "not a regular file")
            raise error(Problem(f"{what} {path}", f"is {kind}, not a regular file"))
        if st.st_size > max_bytes:
            raise error(Problem(f"{what} {path}", f"is {st.st_size} bytes, larger than the {_size(max_bytes)} "
                                f"limit for {what}s" + (f" ({limit_note})" if limit_note else "")))
        os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def _size(n: int) -> str:
    return f"{n >> 20} MiB" if n % (1 << 20) == 0 else f"{n >> 10} KiB"


def decode_problem(head: bytes, offset: int, where: str) -> Problem:
    """The problem of a file whose first byte that is not UTF-8 is at ``offset``; ``head`` its first bytes."""
    hint = ""
    if head[:2] in (codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE):
        hint = " (the file starts with a UTF-16 byte-order mark: save it as UTF-8)"
    elif b"\0" in head:
        hint = " (it holds NUL bytes: a binary file, or UTF-16 text; save it as UTF-8 text)"
    byte = f" (0x{head[offset]:02x})" if offset < len(head) else ""
    return Problem(where, f"is not UTF-8 text: byte {offset}{byte} does not decode{hint}")


def first_bad_byte(f: BinaryIO) -> tuple[bytes, int]:
    """The file's first 4 KiB and the offset of its first byte that is not UTF-8 (read again in blocks)."""
    f.seek(0)
    dec = codecs.getincrementaldecoder("utf-8")()
    head, done = f.read(4096), 0
    f.seek(0)
    while True:
        block = f.read(1 << 20)
        pending = len(dec.getstate()[0])  # bytes of an incomplete character held from the last block
        try:
            dec.decode(block, final=not block)
        except UnicodeDecodeError as e:
            return head, done - pending + e.start
        if not block:
            return head, done
        done += len(block)


def text_lines(f: BinaryIO, where: str, max_chars: int,
               error: type[DesignError] = DesignError) -> Iterator[tuple[int, str]]:
    """(line number from 1, line without its end) of a UTF-8 file (BOM allowed), at most ``max_chars``
    characters each; ``error`` naming ``where`` for a byte that is not UTF-8, a NUL character or a
    longer line."""
    text = io.TextIOWrapper(f, encoding="utf-8-sig", errors="strict", newline="")
    line_no = 0
    try:
        while True:
            line = text.readline(max_chars + 2)  # room for "\r\n"
            if not line:
                return
            line_no += 1
            body = line.rstrip("\r\n")
            if len(body) > max_chars:
                raise error(Problem(f"{where}: line {line_no}", f"is longer than {max_chars} characters "
                                    "(no row of this file needs that many)"))
            if "\0" in body:
                raise error(Problem(f"{where}: line {line_no}", "holds a NUL character: a binary file, "
                                    "or UTF-16 text (save it as UTF-8 text)"))
            yield line_no, body
    except UnicodeDecodeError:
        raise error(decode_problem(*first_bad_byte(f), where)) from None
    finally:
        text.detach()

"""Reading a design file's JSON text without trusting it.

Python's ``json`` module accepts more than a design file may hold: NaN, Infinity and numbers that
overflow a float (``1e400`` → inf; a 400-digit integer breaks every later float division),
repeated keys in one object (the last silently wins), lone UTF-16 surrogates (``"\\ud800"`` decodes
to a string that cannot be written back as UTF-8), and nesting deep enough to exhaust the
interpreter's stack. This module reads at most :data:`MAX_FILE_BYTES`, decodes, and returns plain
dicts and lists together with every such problem, each naming its field.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

from cppr_fab.model.errors import DesignError, Problem

#: Largest design file read, bytes (1 MiB). The biggest legal design — 2 000 notch rows — is
#: about 150 kB; anything larger is refused before it is parsed, let alone copied into a report.
MAX_FILE_BYTES = 1 << 20
#: Deepest nesting of objects and arrays accepted (a design file nests at most 6 deep).
MAX_DEPTH = 32
#: An integer literal longer than this (digits and sign) overflows a float: read it as ±inf so it
#: is refused as a non-finite number instead of raising in a later float conversion.
_MAX_INT_CHARS = 300


class _Object(dict):
    """A decoded JSON object that remembers which of its keys were repeated."""

    duplicates: tuple[str, ...] = ()


def _pairs(pairs: list[tuple[str, Any]]) -> _Object:
    obj = _Object(pairs)
    if len(obj) != len(pairs):
        seen: set[str] = set()
        obj.duplicates = tuple(k for k, _ in pairs if k in seen or seen.add(k))
    return obj


def _int(text: str) -> int | float:
    return float(text) if len(text) > _MAX_INT_CHARS else int(text)


def field_path(parts) -> str:
    """``outer_tube.od``, ``notches.rows[3].h`` … for a list of keys and indices; ``(design)`` for []."""
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{_safe(p)}" if out else _safe(p))
    return out or "(design)"


def _safe(text: str) -> str:
    """``text`` printable as UTF-8 whatever it holds (lone surrogates become ``\\udXXX``)."""
    return text.encode("utf-8", "backslashreplace").decode("utf-8")


def _surrogate_problem(text: str, path: list, what: str) -> Problem | None:
    try:
        text.encode("utf-8")
    except UnicodeEncodeError as e:
        return Problem(field_path(path), f"{what} holds a lone UTF-16 surrogate "
                       f"{_safe(text[e.start])} at character {e.start}: not Unicode text")
    return None


def plain(value: Any, path: list | None = None) -> tuple[Any, list[Problem]]:
    """``value`` as plain dicts and lists, and every problem JSON let through (see the module doc).

    Works on what :func:`read_json` decoded and on any Python value a caller built, so
    :func:`~cppr_fab.app.design_file.parse_design` applies the same rules to both.
    """
    problems: list[Problem] = []
    out = _plain(value, [] if path is None else path, problems)
    return out, problems


def _plain(value: Any, path: list, problems: list[Problem]) -> Any:
    if len(path) > MAX_DEPTH:
        problems.append(Problem(field_path(path[:MAX_DEPTH]), f"nested deeper than {MAX_DEPTH} levels "
                                "(a design file nests at most 6 deep)"))
        return None
    if isinstance(value, bool) or value is None:
        return value
    if isinstance(value, float):
        if not math.isfinite(value):
            problems.append(Problem(field_path(path), "must be a finite number (not NaN, not Infinity, "
                                "not beyond ±1.8e308)", value))
        return value
    if isinstance(value, int):
        if abs(value) > sys.float_info.max:
            problems.append(Problem(field_path(path), "must be a finite number (this integer overflows a float)"))
        return value
    if isinstance(value, str):
        bad = _surrogate_problem(value, path, "text")
        if bad is not None:
            problems.append(bad)
        return value
    if isinstance(value, dict):
        for key in getattr(value, "duplicates", ()):
            problems.append(Problem(field_path([*path, key]), "duplicate key: a JSON object may give each key "
                                    "once (otherwise the last would silently win)"))
        out = {}
        for k, v in value.items():
            bad = _surrogate_problem(k, [*path, k], "the key") if isinstance(k, str) else None
            if bad is not None:
                problems.append(bad)
            out[k] = _plain(v, [*path, k], problems)
        return out
    if isinstance(value, (list, tuple)):
        return [_plain(v, [*path, k], problems) for k, v in enumerate(value)]
    return value  # other Python values: the schema names their wrong type


def read_json(path: Path, what: str = "design file", max_bytes: int = MAX_FILE_BYTES,
              limit_note: str = "2 000 notch rows take about 150 kB") -> Any:
    """The decoded content of the JSON file at ``path`` (a regular file of at most ``max_bytes``), plain,
    or DesignError naming every problem (``what`` names the file in the size message).

    Raises OSError when the file cannot be read.
    """
    from cppr_fab.app.input_files import open_regular

    with open_regular(path, what, 1 << 62) as f:  # a FIFO or a device is refused, not waited on
        raw = f.read(max_bytes + 1)
    if len(raw) > max_bytes:
        raise DesignError(Problem("(file)", f"larger than the {max_bytes // 1024} KiB limit for {what}s "
                                  f"({limit_note})"))
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise DesignError(Problem("(file)", f"not UTF-8 text: {e.reason} at byte {e.start}")) from None
    try:
        data = json.loads(text, object_pairs_hook=_pairs, parse_int=_int)
    except json.JSONDecodeError as e:
        raise DesignError(Problem("(file)", f"not valid JSON: {e.msg} at line {e.lineno} column {e.colno}")) from None
    except RecursionError:
        raise DesignError(Problem("(file)", f"nested too deeply (a design file nests at most {MAX_DEPTH} "
                                  "levels)")) from None
    data, problems = plain(data)
    if problems:
        raise DesignError(problems)
    return data

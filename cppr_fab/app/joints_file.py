"""Joint sets for ``simulate --joints``: a JSON, CSV or ``.npy`` file, read without trusting it.

Every format gives m joint sets of a K-segment robot as one (m, 1 + 2K) array of columns
``z0_mm, q1_mm, theta1_deg, q2_mm, theta2_deg, …`` (proximal segment first; mm and degrees), then
bounded the same way (:func:`check_bounds`). docs/inputs.md documents the formats and bounds.

* ``.json`` (at most :data:`MAX_JSON_BYTES`, about 10 000 sets): a list of
  ``{"z0_mm": mm, "segments": [{"q_mm": mm, "theta_deg": deg}, …]}`` (z0_mm and theta_deg optional, 0).
* ``.csv`` (at most :data:`MAX_SETS` rows, :data:`MAX_CSV_BYTES`): a header naming the columns
  (any order; ``z0_mm`` and the ``thetaK_deg`` optional, 0), then one set per line of ASCII decimal
  numbers. A whole block of lines is checked for its characters and converted by ``numpy.loadtxt``
  (10⁶ sets in about 2 s of CPU, :func:`_fast`); only a block that does not pass is read line by line to
  name its problems.
* ``.npy`` (at most :data:`MAX_SETS` rows): a 2-D array of a real numeric dtype, columns as above
  (all of them), read without pickles.

Bounds (refused, exit 2): |z0| ≤ :data:`Z0_BOUND_MM` and |q| ≤ :data:`Q_BOUND_MM` (the design file's
own bounds on z0_range and q_min/q_max), q below the segment's pull limit Σh (the model has no
equilibrium there) and not a push of a one-notch segment, |θ| ≤ :data:`THETA_BOUND_DEG`. A set
within those bounds but outside the segments' actuation ranges or z0_range is evaluated and
flagged (``OUTSIDE``).
"""

from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np

from cppr_fab.app.input_files import MAX_LISTED, NUMBER, Problems, decode_problem, first_bad_byte, open_regular
from cppr_fab.model.errors import DesignError, Problem

__all__ = ["JointsError", "MAX_CSV_BYTES", "MAX_JSON_BYTES", "MAX_SETS", "Q_BOUND_MM", "THETA_BOUND_DEG",
           "Z0_BOUND_MM", "JointSets", "columns", "read_joints"]

#: Largest JSON joints file, bytes: a set of two segments takes about 100 bytes, so about 10 000 sets.
MAX_JSON_BYTES = 1 << 20
#: Most joint sets in a CSV or .npy file.
MAX_SETS = 1_000_000
#: Largest CSV joints file, bytes: 10⁶ sets of four segments, nine 24-character numbers each.
MAX_CSV_BYTES = 256 << 20
#: Longest CSV line, characters.
MAX_LINE_CHARS = 1024
#: Absolute bounds: the design file's bounds on actuation.z0_range and q_min/q_max (mm), a full turn.
Z0_BOUND_MM, Q_BOUND_MM, THETA_BOUND_DEG = 1000.0, 1000.0, 360.0
_BLOCK_CHARS = 1 << 20


class JointsError(DesignError):
    """A joints file that cannot be evaluated: each problem names the file and the set's field."""

    kind = "invalid joints file"


def columns(K: int) -> list[str]:
    """The columns of a K-segment robot's joint sets, in order."""
    return ["z0_mm"] + [c for k in range(1, K + 1) for c in (f"q{k}_mm", f"theta{k}_deg")]


class JointSets:
    """m joint sets read from ``source``: ``values`` (m, 1 + 2K) in :func:`columns` order (mm, degrees);
    ``where(i, c)`` names set i's column c as the file does (``joints[3].segments[1].q_mm``, ``line 5,
    column q2_mm``, ``row 3, column q2_mm``), and with c None the set (``joints[3]``, ``line 5``)."""

    def __init__(self, source: str, values: np.ndarray, where):
        self.source, self.values, self.where = source, values, where

    @property
    def m(self) -> int:
        return self.values.shape[0]

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(z0 (m,) mm, q (m, K) mm, theta (m, K) rad)."""
        v = self.values
        return v[:, 0].copy(), v[:, 1::2].copy(), np.radians(v[:, 2::2])


def read_joints(path: Path, K: int) -> JointSets:
    """The joint sets in the file at ``path`` (format by its suffix); JointsError naming the file and
    field of every problem (the first 20, and how many more); OSError when it cannot be opened."""
    suffix = path.suffix.lower()
    if suffix not in (".json", ".csv", ".npy"):
        raise JointsError(Problem(f"joints file {path}", "must end in .json, .csv or .npy (the format: "
                                  "docs/inputs.md)", path.suffix or None))
    return {".json": _read_json, ".csv": _read_csv, ".npy": _read_npy}[suffix](path, K)


# --------------------------------------------------------------------------- JSON


def _read_json(path: Path, K: int) -> JointSets:
    from cppr_fab.app.json_reader import read_json

    source = str(path)
    try:
        data = read_json(path, what="joints file", max_bytes=MAX_JSON_BYTES,
                         limit_note=f"about 10 000 sets; more as .csv or .npy, up to {MAX_SETS} sets")
    except JointsError:
        raise
    except DesignError as e:  # read_json names the field from the file's root: joints[3]…
        raise JointsError([_renamed(p, source) for p in e.problems]) from None
    return parse_joints(data, K, source)


def _renamed(p: Problem, source: str) -> Problem:
    """A problem of :func:`json_reader.read_json` named for the joints file (``(file)``, ``[3].z0_mm``)."""
    if p.field == "(file)":
        return Problem(f"joints file {source}", p.message, p.value)
    if p.field.startswith("["):
        return Problem(f"{source}: joints{p.field}", p.message, p.value)
    return p  # already names the file (open_regular)


def parse_joints(data, K: int, source: str = "joints") -> JointSets:
    """Joint sets from decoded JOINTS.json; JointsError naming ``source`` and the entry."""
    problems = Problems()
    if not isinstance(data, list) or not data:
        raise JointsError(Problem(f"{source}: (file)", "expected a non-empty list of joint sets "
                                  "[{\"z0_mm\": mm, \"segments\": [{\"q_mm\": mm, \"theta_deg\": deg}, …]}, …]"))
    values = np.zeros((len(data), 1 + 2 * K))

    def num(v, where):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            problems.add(Problem(where, "expected a number", v if isinstance(v, str) else None))
            return 0.0
        return float(v)

    for i, js in enumerate(data):
        where = f"{source}: joints[{i}]"
        if not isinstance(js, dict) or set(js) - {"z0_mm", "segments"} or "segments" not in js:
            problems.add(Problem(where, "expected {\"z0_mm\": mm, \"segments\": [{\"q_mm\": mm, \"theta_deg\": deg}, "
                                 "…]} (z0_mm optional, 0)"))
            continue
        values[i, 0] = num(js.get("z0_mm", 0.0), f"{where}.z0_mm")
        segs = js["segments"]
        if not isinstance(segs, list) or len(segs) != K:
            problems.add(Problem(f"{where}.segments", f"the robot has {K} segment(s): give one entry each"))
            continue
        for k, s in enumerate(segs):
            w = f"{where}.segments[{k}]"
            if not isinstance(s, dict) or set(s) - {"q_mm", "theta_deg"} or "q_mm" not in s:
                problems.add(Problem(w, "expected {\"q_mm\": mm, \"theta_deg\": deg} (theta_deg optional, 0)"))
                continue
            values[i, 1 + 2 * k] = num(s["q_mm"], f"{w}.q_mm")
            values[i, 2 + 2 * k] = num(s.get("theta_deg", 0.0), f"{w}.theta_deg")
    problems.raise_if_any(JointsError)

    def where(i, c):
        if c is None:
            return f"joints[{i}]"
        return f"joints[{i}].z0_mm" if c == 0 else f"joints[{i}].segments[{(c - 1) // 2}]." + (
            "q_mm" if c % 2 else "theta_deg")

    return JointSets(source, values, where)


# --------------------------------------------------------------------------- CSV


def _header(text: str, K: int, source: str) -> list[int]:
    """For each column of the file, its index in :func:`columns`; JointsError for a wrong header."""
    names = [h.strip() for h in text.split(",")]
    allowed = columns(K)
    required = [f"q{k}_mm" for k in range(1, K + 1)]
    missing = [c for c in required if c not in names]
    unknown = [c[:40] for c in names if c not in allowed]
    if missing or unknown or len(set(names)) != len(names):
        bad = [f"missing {c}" for c in missing] + [f"unknown {c!r}" for c in unknown[:5]]
        bad += ["a column named twice"] if len(set(names)) != len(names) else []
        raise JointsError(Problem(f"{source}: line 1 (header)", f"must name the columns {','.join(allowed)} "
                                  f"(any order; z0_mm and thetaK_deg optional, 0) for this {K}-segment robot: "
                                  + "; ".join(bad), text[:200]))
    return [allowed.index(c) for c in names]


def _read_csv(path: Path, K: int) -> JointSets:
    source = str(path)
    with open_regular(path, "joints file", MAX_CSV_BYTES, JointsError, f"{MAX_SETS} sets") as f:
        text = io.TextIOWrapper(f, encoding="utf-8-sig", errors="strict", newline="")
        try:
            return _csv_sets(text, K, source)
        except UnicodeDecodeError:
            raise JointsError(decode_problem(*first_bad_byte(f), source)) from None
        finally:
            text.detach()


def _csv_sets(text, K: int, source: str) -> JointSets:
    head = text.readline(MAX_LINE_CHARS + 2)
    if not head.strip():
        raise JointsError(Problem(f"{source}: line 1 (header)", f"expected the header {','.join(columns(K))}"))
    order = _header(head.rstrip("\r\n"), K, source)
    cell = r"[ \t]*" + NUMBER.pattern + r"[ \t]*"
    row_re = re.compile(",".join([cell] * len(order)), re.ASCII)
    blocks, problems, line, sets = [], Problems(), 1, 0
    while True:
        block = text.read(_BLOCK_CHARS)
        if not block:
            break
        if not block.endswith("\n"):
            rest = text.readline(MAX_LINE_CHARS + 2)
            block += rest
            if not block.endswith("\n"):
                if len(rest) >= MAX_LINE_CHARS + 2:
                    raise JointsError(Problem(f"{source}: line {line + block.count(chr(10)) + 1}",
                                              f"is longer than {MAX_LINE_CHARS} characters"))
                block += "\n"  # the last line without its end
        n_lines = block.count("\n")
        values = None if problems else _fast(block, n_lines, len(order))
        if values is not None:
            sets += n_lines
            if sets > MAX_SETS:
                break
            blocks.append(values)
        else:
            sets += _diagnose(block, line, row_re, len(order), source, problems)
        line += n_lines
    if sets > MAX_SETS:
        problems.add(Problem(f"{source}", f"more than {MAX_SETS} joint sets (the bound on a CSV joints file)"))
    if sets == 0 and not problems:
        problems.add(Problem(f"{source}", "has no joint sets after the header"))
    problems.raise_if_any(JointsError)
    got = np.concatenate(blocks) if len(blocks) > 1 else blocks[0]
    values = np.zeros((got.shape[0], 1 + 2 * K))
    values[:, order] = got
    names = columns(K)

    def where(i, c):  # lines are sets in order: blank lines are refused, so set i is line i + 2
        return f"line {i + 2}" + ("" if c is None else f", column {names[c]}")

    return JointSets(source, values, where)


_CHARS = re.compile(r"[0-9eE+\-., \t\r\n]*", re.ASCII)


def _fast(block: str, n_lines: int, width: int) -> np.ndarray | None:
    """The (n_lines, width) numbers of a block of whole lines, or None when it is not only such lines.

    Only the characters of ASCII decimal numbers, commas and blanks pass the first test, so what
    numpy.loadtxt then converts (Python's float syntax) is exactly :data:`NUMBER` (no inf, nan,
    ``_`` or other digits can be left); loadtxt itself refuses a malformed number, a line of other
    width or of blanks only, and an empty line (which it skips) leaves fewer rows than lines.
    (Searching for such lines first took a quarter of the reading time.)
    """
    if _CHARS.fullmatch(block) is None:
        return None
    try:
        values = np.loadtxt(io.StringIO(block), delimiter=",", ndmin=2, dtype=float, comments=None)
    except ValueError:
        return None
    return values if values.shape == (n_lines, width) else None


def _diagnose(block: str, first_line: int, row_re, width: int, source: str, problems: Problems) -> int:
    """Name the problems of the lines of ``block`` (line numbers after ``first_line``); their count of sets."""
    lines = block.split("\n")[:-1]
    for k, text in enumerate(lines, start=first_line + 1):
        text = text.rstrip("\r")
        if row_re.fullmatch(text) is not None:
            continue
        if len(text) > MAX_LINE_CHARS:
            problems.add(Problem(f"{source}: line {k}", f"is longer than {MAX_LINE_CHARS} characters"))
            continue
        cells = text.split(",")
        if not text.strip():
            problems.add(Problem(f"{source}: line {k}", "is blank: one joint set per line"))
        elif len(cells) != width:
            problems.add(Problem(f"{source}: line {k}", f"has {len(cells)} fields, the header {width}", text[:80]))
        else:
            for c, v in enumerate(cells):
                if NUMBER.fullmatch(v.strip()) is None:
                    problems.add(Problem(f"{source}: line {k}, field {c + 1}", "must be an ASCII decimal "
                                         "number (no inf, nan or other digits)", v.strip()[:40]))
    return len(lines)


# --------------------------------------------------------------------------- .npy


def _read_npy(path: Path, K: int) -> JointSets:
    source = str(path)
    width = 1 + 2 * K
    limit = MAX_SETS * width * 16 + (1 << 16)  # the largest allowed array of 16-byte numbers and its header
    with open_regular(path, "joints file", limit, JointsError, f"{MAX_SETS} sets") as f:
        try:
            version = np.lib.format.read_magic(f)
            read = {(1, 0): np.lib.format.read_array_header_1_0, (2, 0): np.lib.format.read_array_header_2_0}
            if version not in read:
                raise ValueError(f".npy format version {version[0]}.{version[1]} (1.0 and 2.0 are read)")
            shape, _, dtype = read[version](f, max_header_size=10_000)
        except (ValueError, OSError, SyntaxError, TypeError) as e:
            raise JointsError(Problem(f"{source}", f"is not a .npy array file: {e}")) from None
        if dtype.kind not in "fiu" or dtype.hasobject or dtype.names is not None:
            raise JointsError(Problem(f"{source}", f"must hold real numbers, not dtype {dtype}"))
        if len(shape) != 2 or shape[1] != width or not 1 <= shape[0] <= MAX_SETS:
            raise JointsError(Problem(f"{source}", f"must be an (m, {width}) array, 1 ≤ m ≤ {MAX_SETS}, of the "
                                      f"columns {','.join(columns(K))}", list(shape)))
        f.seek(0)
        try:
            values = np.asarray(np.load(f, allow_pickle=False), dtype=float)
        except (ValueError, OSError, EOFError) as e:
            raise JointsError(Problem(f"{source}", f"cannot be read as a .npy array: {e}")) from None
    names = columns(K)

    def where(i, c):
        return f"row {i}" + ("" if c is None else f", column {names[c]}")

    return JointSets(source, values, where)


# --------------------------------------------------------------------------- bounds


def check_bounds(rr, sets: JointSets) -> None:
    """JointsError naming every joint beyond its absolute bound (module docstring), the first 20 listed."""
    from cppr_fab.model.mechanics import notch_pairs

    v = sets.values
    K = rr.m
    lo, hi, why = np.empty(1 + 2 * K), np.empty(1 + 2 * K), [""] * (1 + 2 * K)
    lo[0], hi[0] = -Z0_BOUND_MM, Z0_BOUND_MM
    why[0] = f"must be a finite z0 within ±{Z0_BOUND_MM:g} mm (the bound on actuation.z0_range)"
    for k, seg in enumerate(rr.segments):
        p = notch_pairs(seg.design)
        pull = float(np.sum(p.h))
        top = min(Q_BOUND_MM, np.nextafter(pull, -np.inf))
        bottom = 0.0 if p.n == 1 else -Q_BOUND_MM
        lo[1 + 2 * k], hi[1 + 2 * k] = bottom, top
        why[1 + 2 * k] = (f"must be a finite q in [{bottom:g}, {pull:.6g}) mm: segment {k + 1}'s pull limit is "
                          f"Σh = {pull:.6g} mm" + (" and a one-notch segment cannot be pushed" if p.n == 1 else
                                                    f", the bound on q_min/q_max ±{Q_BOUND_MM:g} mm"))
        lo[2 + 2 * k], hi[2 + 2 * k] = -THETA_BOUND_DEG, THETA_BOUND_DEG
        why[2 + 2 * k] = f"must be a finite rotation within ±{THETA_BOUND_DEG:g} degrees"
    with np.errstate(invalid="ignore"):
        bad = ~((v >= lo) & (v <= hi))  # NaN fails both
    if not bad.any():
        return
    problems = Problems()
    rows, cols = np.nonzero(bad)  # row-major: set by set
    for i, c in zip(rows[:MAX_LISTED].tolist(), cols[:MAX_LISTED].tolist()):
        problems.add(Problem(f"{sets.source}: {sets.where(i, c)}", why[c], float(v[i, c])))
    problems.count = int(rows.size)
    problems.raise_if_any(JointsError)

"""Tracking points as JSON and CSV, and measured points read back from CSV.

CSV columns, one row per point and actuation (the same for the model's points and a measurement)::

    q_mm,notch,x_mm,z_mm,angle_deg

``notch`` is 1 … n for the base of that notch or ``tip``; x_mm, z_mm in the robot base frame
(origin at the outer tube's proximal end, z along the unactuated axis, x the bending direction), or
in the ``notch1`` frame when asked (origin at notch 1's base; :mod:`cppr_fab.model.frames`);
angle_deg the heading from +z toward +x. In a measurement ``angle_deg`` may be left out (a camera tracking dots
gives positions only); every q must give every notch 1 … n once (the shape error averages over all
of them), the tip is optional.

A measurement file is read as every input file is (:mod:`cppr_fab.app.input_files`: a regular
file, strict UTF-8, ASCII numbers, the first 20 problems listed), streamed line by line into
arrays of at most :data:`MAX_ROWS` rows, each number within :data:`BOUNDS`. Rows are grouped by
q in numpy (sorting, not a dict per row), so 10⁵ rows read in about half a second of CPU.
"""

from __future__ import annotations

import contextlib
import csv
import math
import re
from array import array
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cppr_fab.app.input_files import MAX_LISTED, NUMBER, Problems, open_regular, text_lines
from cppr_fab.model.errors import DesignError, Problem
from cppr_fab.model.frames import DESCRIPTIONS
from cppr_fab.model.tracking import Tracking

__all__ = ["COLUMNS", "MAX_BYTES", "MAX_ROWS", "Measured", "MeasurementError", "read_measured_csv",
           "read_measured_file", "tracking_csv", "tracking_json"]

COLUMNS = ("q_mm", "notch", "x_mm", "z_mm", "angle_deg")


class MeasurementError(DesignError):
    """A measured-points CSV that cannot be compared: each problem names the line and column
    (exit code 2, like any bad input)."""

    kind = "invalid measurement"

_REQUIRED = ("q_mm", "notch", "x_mm", "z_mm")
#: Most data rows in one measurement file: a camera at 30 frames/s tracking 10 notches for an hour
#: gives 10⁶ rows.
MAX_ROWS = 1_000_000
#: Largest measurement file, bytes: 10⁶ rows of five 24-character numbers.
MAX_BYTES = 128 << 20
#: Longest line, characters (five numbers of at most 40 characters, separators, quotes and spaces).
MAX_LINE_CHARS = 512
#: Bound on each number: |q| as the design file's actuation.q_min/q_max; positions within 10 m of the
#: origin (beyond is a unit mistake, not a measurement of a robot); a heading within ten turns.
BOUNDS = {"q_mm": 1000.0, "x_mm": 10_000.0, "z_mm": 10_000.0, "angle_deg": 3600.0}
#: Decimals written: 1e-6 mm and 1e-6 degrees, far below any camera's resolution.
_DECIMALS = 6


def _label(k: int, n: int) -> str:
    return "tip" if k == n else str(k + 1)


def _num(v: float) -> float:
    """Rounded to the written decimals (−0 written as 0), so JSON and CSV give the same numbers."""
    r = round(float(v), _DECIMALS)
    return 0.0 if r == 0 else r


def tracking_json(tr: Tracking) -> dict:
    """report.json's ``tracking`` block: per q, every notch base and the tip (mm, degrees)."""
    n = tr.n
    return {
        "frame": tr.frame,
        "frame_definition": DESCRIPTIONS[tr.frame] + "; angle_deg = heading from +z toward +x",
        "columns": list(COLUMNS),
        "length_mm": tr.length,
        "configurations": [
            {"q_mm": float(q), "points": [
                {"notch": k + 1 if k < n else "tip", "x_mm": _num(tr.x[i, k]), "z_mm": _num(tr.z[i, k]),
                 "angle_deg": _num(math.degrees(tr.angle[i, k]))} for k in range(n + 1)]}
            for i, q in enumerate(tr.q)],
    }


def tracking_csv(tr: Tracking) -> str:
    """The tracking points as CSV text (header :data:`COLUMNS`), q by q, notches base to tip."""
    out = [",".join(COLUMNS)]
    f = f"{{:.{_DECIMALS}f}}"
    for i, q in enumerate(tr.q):
        for k in range(tr.n + 1):
            vals = (tr.x[i, k], tr.z[i, k], math.degrees(tr.angle[i, k]))
            out.append(",".join([repr(float(q)), _label(k, tr.n), *(f.format(_num(v)) for v in vals)]))
    return "\n".join(out) + "\n"


@dataclass(frozen=True)
class Measured:
    """Measured points per actuation: q (m,) mm in file order; bases (m, n, 2) notch-base (x, z),
    mm; tips (m, 2), NaN where a configuration has no tip row; rows (m,) the first CSV line of each q."""

    q: np.ndarray
    bases: np.ndarray
    tips: np.ndarray
    rows: tuple[int, ...]


def read_measured_file(path: Path, n: int) -> Measured:
    """:func:`read_measured_csv` of the file at ``path`` (a regular file of at most :data:`MAX_BYTES`),
    streamed line by line; MeasurementError naming the file (OSError if it cannot be opened)."""
    source = str(path)
    with open_regular(path, "measurement file", MAX_BYTES, MeasurementError,
                      f"{MAX_ROWS:,} rows of 5 numbers".replace(",", " ")) as f:
        with contextlib.closing(text_lines(f, source, MAX_LINE_CHARS, MeasurementError)) as lines:
            return _read(lines, n, source)


def read_measured_csv(text: str, n: int, source: str = "measured CSV") -> Measured:
    """Parse a measurement for a robot with ``n`` notches; raise MeasurementError naming the line and column
    of every problem (line 1 is the header; the first :data:`~cppr_fab.app.input_files.MAX_LISTED`
    problems are listed, the rest counted)."""
    lines = ((k, ln.rstrip("\r")) for k, ln in enumerate(text.removeprefix("\ufeff").split("\n"), start=1))
    return _read(lines, n, source)


def _cells(text: str, line: int, source: str) -> list[str]:
    """The fields of one CSV line (quotes allowed, no line break inside a field)."""
    try:
        return next(csv.reader([text], strict=True), [])
    except csv.Error as e:
        raise MeasurementError(Problem(f"{source}: line {line}", f"is not a CSV record: {e}")) from None


def _number(cell: str, bound: float) -> float | None:
    """``cell`` as a float when it is an ASCII decimal number within ±bound, else None."""
    if NUMBER.fullmatch(cell) is None:
        return None
    v = float(cell)
    return v if abs(v) <= bound else None


def _notch(cell: str, n: int) -> int | None:
    """0 … n − 1 for notch 1 … n written in ASCII digits, n for ``tip``, else None."""
    if cell.lower() == "tip":
        return n
    if cell.isascii() and cell.isdigit() and 1 <= int(cell) <= n:
        return int(cell) - 1
    return None


def _read(lines, n: int, source: str) -> Measured:
    problems = Problems()
    first = next(lines, None)
    header = [h.strip() for h in _cells(first[1], 1, source)] if first is not None else []
    missing = [c for c in _REQUIRED if c not in header]
    unknown = [c for c in header if c not in COLUMNS]
    if not header or missing or unknown or len(set(header)) != len(header):
        msg = "the header must name the columns " + ",".join(COLUMNS) + " (angle_deg optional)"
        bad = ", ".join([f"missing {c}" for c in missing] + [f"unknown {c[:40]!r}" for c in unknown[:5]]
                        + (["a column named twice"] if len(set(header)) != len(header) else []))
        raise MeasurementError(Problem(f"{source}: line 1 (header)", msg + (f"; {bad}" if bad else ""),
                                       ",".join(header)[:200]))
    col = {c: header.index(c) for c in header}
    numeric = [(c, col[c], BOUNDS[c]) for c in ("q_mm", "x_mm", "z_mm", "angle_deg") if c in col]
    i_notch, width = col["notch"], len(header)
    # The common line, unquoted, matched whole by one expression (the per-field path below would
    # decide the same; it runs only for the lines this does not match)
    cell = {c: r"[ \t]*(" + (r"[0-9]+|[Tt][Ii][Pp]" if c == "notch" else NUMBER.pattern) + r")[ \t]*" for c in header}
    fast = re.compile(",".join(cell[c] for c in header), re.ASCII)
    iq, ix, iz = col["q_mm"], col["x_mm"], col["z_mm"]
    ia = col.get("angle_deg")
    bq, bx = BOUNDS["q_mm"], BOUNDS["x_mm"]
    ba = BOUNDS["angle_deg"]
    q, x, z = array("d"), array("d"), array("d")
    notch, rows = array("l"), array("l")
    count = 0
    for line, text in lines:
        m = fast.fullmatch(text)
        if m is not None:
            g = m.groups()
            vq, vx, vz = float(g[iq]), float(g[ix]), float(g[iz])
            k = _notch(g[i_notch], n)
            if (k is not None and abs(vq) <= bq and abs(vx) <= bx and abs(vz) <= bx
                    and (ia is None or abs(float(g[ia])) <= ba)):
                count += 1
                if count > MAX_ROWS:
                    break
                q.append(vq)
                x.append(vx)
                z.append(vz)
                notch.append(k)
                rows.append(line)
                continue
        row = _cells(text, line, source)
        if not any(c.strip() for c in row):
            continue  # blank lines are allowed
        count += 1
        if count > MAX_ROWS:
            break
        if len(row) != width:
            problems.add(Problem(f"{source}: line {line}", f"has {len(row)} fields, the header {width}",
                                 ",".join(row)[:80]))
            continue
        vals, ok = {}, True
        for c, i, bound in numeric:
            v = _number(row[i].strip(), bound)
            if v is None:
                problems.add(Problem(f"{source}: line {line}, column {c}", "must be a decimal number within "
                                     f"±{bound:g} " + ("degrees" if c == "angle_deg" else "mm"), row[i].strip()[:40]))
                ok = False
            vals[c] = v
        k = _notch(row[i_notch].strip(), n)
        if k is None:
            problems.add(Problem(f"{source}: line {line}, column notch", f"must be a notch number 1 … {n} "
                                 "(ASCII digits) or 'tip'", row[i_notch].strip()[:40]))
        elif ok:
            q.append(vals["q_mm"])
            x.append(vals["x_mm"])
            z.append(vals["z_mm"])
            notch.append(k)
            rows.append(line)
    if count > MAX_ROWS:
        problems.add(Problem(f"{source}: line {line}", f"more than {MAX_ROWS} data rows (the bound on a "
                             "measurement file): split the measurement"))
    if count == 0 and not problems:
        problems.add(Problem(f"{source}", "has no data rows"))
    problems.raise_if_any(MeasurementError)
    return _group(np.asarray(q, float), np.asarray(notch, np.int64), np.asarray(x, float), np.asarray(z, float),
                  np.asarray(rows, np.int64), n, source)


def _group(q, k, x, z, line, n: int, source: str) -> Measured:
    """The rows grouped by q in file order (every notch once per q, the tip optional)."""
    problems = Problems()
    _, first, inv = np.unique(q, return_index=True, return_inverse=True)
    rank = np.empty(first.size, np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(first.size)
    g = rank[inv.ravel()]  # configuration of every row, numbered in file order
    G = first.size
    key = g * (n + 1) + k
    order = np.argsort(key, kind="stable")  # rows of one (q, notch) together, in file order
    ks = key[order]
    start = np.r_[True, ks[1:] != ks[:-1]]  # the first row of each (q, notch) in file order
    run_first = line[order[start]][np.cumsum(start) - 1]  # per sorted row: the line of its key's first row
    sk = order[~start]  # every row that repeats an earlier one
    if sk.size:
        first_line_of = np.empty(q.size, np.int64)
        first_line_of[order] = run_first
        for i in np.sort(sk)[:MAX_LISTED]:
            problems.add(Problem(f"{source}: line {line[i]}, column notch", f"repeats notch {_label(int(k[i]), n)} "
                                 f"at q = {q[i]:g} mm (first on line {first_line_of[i]})", _label(int(k[i]), n)))
        problems.count += max(0, int(sk.size) - MAX_LISTED)
    present = np.zeros((G, n + 1), bool)
    present[g, k] = True
    lacking = np.flatnonzero(~present[:, :n].all(axis=1))
    starts = np.sort(first)  # each configuration's first row, in file order
    first_line, qs = line[starts], q[starts]
    for gi in lacking[:MAX_LISTED]:
        absent = [str(j + 1) for j in np.flatnonzero(~present[gi, :n])]
        shown = ", ".join(absent[:10]) + (f" … ({len(absent)} in all)" if len(absent) > 10 else "")
        problems.add(Problem(f"{source}: line {first_line[gi]}, column notch", f"q = {qs[gi]:g} mm lacks notch(es) "
                             f"{shown}: the shape error needs all {n} notch bases"))
    problems.count += max(0, int(lacking.size) - MAX_LISTED)
    problems.raise_if_any(MeasurementError)
    bases = np.full((G, n + 1, 2), np.nan)
    keep = np.ones(q.size, bool)
    keep[sk] = False
    bases[g[keep], k[keep], 0] = x[keep]
    bases[g[keep], k[keep], 1] = z[keep]
    return Measured(q=qs.copy(), bases=bases[:, :n].copy(), tips=bases[:, n].copy(),
                    rows=tuple(int(v) for v in first_line))

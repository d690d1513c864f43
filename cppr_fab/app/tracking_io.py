"""Tracking points as JSON and CSV, and measured points read back from CSV.

CSV columns, one row per point and actuation (the same for the model's points and a measurement)::

    q_mm,notch,x_mm,z_mm,angle_deg

``notch`` is 1 … n for the base of that notch or ``tip``; x_mm, z_mm in the robot base frame
(origin at the outer tube's proximal end, z along the unactuated axis, x the bending direction), or
in the ``notch1`` frame when asked (origin at notch 1's base; :mod:`cppr_fab.model.frames`);
angle_deg the heading from +z toward +x. In a measurement ``angle_deg`` may be left out (a camera tracking dots
gives positions only); every q must give every notch 1 … n once (the shape error averages over all
of them), the tip is optional.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass

import numpy as np

from cppr_fab.model.errors import DesignError, Problem
from cppr_fab.model.frames import DESCRIPTIONS
from cppr_fab.model.tracking import Tracking

__all__ = ["COLUMNS", "Measured", "MeasurementError", "read_measured_csv", "tracking_csv", "tracking_json"]

COLUMNS = ("q_mm", "notch", "x_mm", "z_mm", "angle_deg")


class MeasurementError(DesignError):
    """A measured-points CSV that cannot be compared: each problem names the line and column
    (exit code 2, like any bad input)."""

    kind = "invalid measurement"

_REQUIRED = ("q_mm", "notch", "x_mm", "z_mm")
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


def read_measured_csv(text: str, n: int, source: str = "measured CSV") -> Measured:
    """Parse a measurement for a robot with ``n`` notches; raise MeasurementError naming the line and column
    of every problem (line 1 is the header)."""
    problems: list[Problem] = []
    reader = csv.reader(io.StringIO(text))
    header = [h.strip() for h in next(reader, [])]
    missing = [c for c in _REQUIRED if c not in header]
    unknown = [c for c in header if c not in COLUMNS]
    if not header or missing or unknown or len(set(header)) != len(header):
        msg = "the header must name the columns " + ",".join(COLUMNS) + " (angle_deg optional)"
        bad = ", ".join([f"missing {c}" for c in missing] + [f"unknown {c!r}" for c in unknown]
                        + (["a column named twice"] if len(set(header)) != len(header) else []))
        raise MeasurementError(Problem(f"{source}: line 1 (header)", msg + (f"; {bad}" if bad else ""), ",".join(header)))
    col = {c: header.index(c) for c in header}
    groups: dict[float, dict] = {}
    for line, row in enumerate(reader, start=2):
        if not any(cell.strip() for cell in row):
            continue  # blank lines are allowed
        if len(row) != len(header):
            problems.append(Problem(f"{source}: line {line}", f"has {len(row)} fields, the header {len(header)}",
                                    ",".join(row)))
            continue
        vals, ok = {}, True
        for c in ("q_mm", "x_mm", "z_mm", "angle_deg"):
            if c not in col:
                continue
            cell = row[col[c]].strip()
            try:
                v = float(cell)
            except ValueError:
                v = math.nan
            if not math.isfinite(v):
                problems.append(Problem(f"{source}: line {line}, column {c}", "must be a finite number in "
                                        + ("degrees" if c == "angle_deg" else "mm"), cell))
                ok = False
            vals[c] = v
        cell = row[col["notch"]].strip()
        if cell.lower() == "tip":
            k = n
        elif cell.isdigit() and 1 <= int(cell) <= n:
            k = int(cell) - 1
        else:
            problems.append(Problem(f"{source}: line {line}, column notch", f"must be a notch number 1 … {n} or "
                                    "'tip'", cell))
            ok = False
        if not ok:
            continue
        g = groups.setdefault(vals["q_mm"], {"line": line, "points": {}})
        if k in g["points"]:
            problems.append(Problem(f"{source}: line {line}, column notch", f"repeats notch {_label(k, n)} at q = "
                                    f"{vals['q_mm']:g} mm (first on line {g['points'][k][0]})", cell))
            continue
        g["points"][k] = (line, vals["x_mm"], vals["z_mm"])
    if not groups and not problems:
        problems.append(Problem(f"{source}", "has no data rows"))
    for q, g in groups.items():
        absent = [str(k + 1) for k in range(n) if k not in g["points"]]
        if absent:
            problems.append(Problem(f"{source}: line {g['line']}, column notch", f"q = {q:g} mm lacks notch(es) "
                                    + ", ".join(absent) + f": the shape error needs all {n} notch bases", None))
    if problems:
        raise MeasurementError(problems)
    qs = list(groups)
    bases = np.array([[groups[q]["points"][k][1:] for k in range(n)] for q in qs], dtype=np.float64)
    tips = np.array([groups[q]["points"].get(n, (0, math.nan, math.nan))[1:] for q in qs], dtype=np.float64)
    return Measured(q=np.array(qs, dtype=np.float64), bases=bases, tips=tips,
                    rows=tuple(groups[q]["line"] for q in qs))

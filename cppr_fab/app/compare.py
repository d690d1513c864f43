"""``cppr-fab compare``: measured tracking points against the model, the paper's RMS shape error.

Reads a CSV of measured notch-base (and optionally tip) positions (:mod:`cppr_fab.app.tracking_io`),
solves the model at every measured q, and writes ``compare.json`` (per q: the RMS error in mm and
as a share of the robot length, every notch's distance, the tip's) and ``fig_compare.png`` into
``DIR/<name>_compare/`` all at once (a staging folder swapped in when complete).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from cppr_fab.app.input_files import MAX_LISTED, Problems
from cppr_fab.app.output import StagingFolder
from cppr_fab.app.tracking_io import Measured, MeasurementError, read_measured_file
from cppr_fab.model import mechanics as mech
from cppr_fab.model.design import Resolved
from cppr_fab.model.errors import Problem
from cppr_fab.model.tracking import rms_shape_error, tracking_points

__all__ = ["TABLE_ROWS", "compare", "dumps_compare", "table", "write_compare"]

DEFINITION = ("err = sqrt(sum_j |P_j - P^_j|^2 / n) / L over the n notch bases (paper Sec. IV-C); P_j measured, "
              "P^_j the model at the same q, L = centreline length from notch 1's base to the tip")


def compare(resolved: Resolved, path: Path, frame: str = "base") -> dict:
    """compare.json's content for the measurement file at ``path``, its x_mm, z_mm in ``frame``
    (docs/frames.md); MeasurementError naming the file, line and column of bad input (OSError when
    it cannot be opened)."""
    d = resolved.design
    source = str(path)
    m = read_measured_file(path, d.notches.n)
    _check_reach(d, m, source)
    try:
        model = tracking_points(d, m.q, frame)
    except ValueError as e:  # _check_reach lets through only what the model solves
        raise MeasurementError(Problem(f"{source}: column q_mm", f"the model cannot be solved: {e}")) from None
    n = d.notches.n
    pred = np.stack([model.x[:, :n], model.z[:, :n]], axis=-1)
    share = rms_shape_error(m.bases, pred, model.length)
    dist = np.linalg.norm(m.bases - pred, axis=2)
    tip_pred = np.column_stack([model.x[:, n], model.z[:, n]])
    tip_err = np.linalg.norm(m.tips - tip_pred, axis=1)
    rms = (share * model.length).tolist()
    results = [{"q_mm": q, "line": line, "rms_error_mm": r, "rms_error_share_of_length": s,
                "max_notch_error_mm": mx, "notch_error_mm": ds, "tip_error_mm": t if math.isfinite(t) else None}
               for q, line, r, s, mx, ds, t in zip(m.q.tolist(), m.rows, rms, share.tolist(), dist.max(axis=1).tolist(),
                                                   dist.tolist(), tip_err.tolist())]
    return {"name": d.name, "source": source, "frame": frame, "definition": DEFINITION, "length_mm": model.length,
            "notches": n, "results": results,
            "_measured": {"q": m.q, "bases": m.bases, "tips": m.tips, "share": share}}


def _check_reach(d, m: Measured, source: str) -> None:
    """MeasurementError naming the line of every q the model cannot reach: pulling to Σh or beyond
    (the pull limit of :func:`mechanics.solve_q`), pushing a one-notch robot."""
    p = mech.notch_pairs(d)
    q_sup = float(np.sum(p.h))
    bad = (m.q >= q_sup) | ((m.q < 0) if p.n == 1 else False)
    problems = Problems()
    for i in np.flatnonzero(bad)[:MAX_LISTED]:
        why = (f"is at or beyond the pull limit Σh = {q_sup:.6g} mm" if m.q[i] >= q_sup
               else "is a push, and a one-notch robot cannot be pushed (notch 1 is blocked for q < 0)")
        problems.add(Problem(f"{source}: line {m.rows[i]}, column q_mm", why, float(m.q[i])))
    problems.count = int(np.count_nonzero(bad))
    problems.raise_if_any(MeasurementError)


#: Rows of the printed table at most; a longer measurement prints its largest errors (compare.json has all).
TABLE_ROWS = 50


def table(result: dict) -> str:
    """The printed table: per measured q (up to :data:`TABLE_ROWS`, else the largest errors) the RMS
    error in mm and as a share of L, the largest notch distance and the tip's, mm."""
    lines = [f"RMS shape error over the {result['notches']} notch bases / L = {result['length_mm']:.4g} mm "
             f"(paper Sec. IV-C); measured points read in the {result['frame']} frame", f"{'q mm':>9} {'RMS mm':>9} {'RMS / L':>9} {'max notch mm':>13} {'tip mm':>9}"]
    rows = result["results"]
    if len(rows) > TABLE_ROWS:
        worst = sorted(range(len(rows)), key=lambda i: -rows[i]["rms_error_mm"])[:TABLE_ROWS]
        lines.append(f"(the {TABLE_ROWS} largest RMS errors of {len(rows)} measured actuations, in file order; "
                     "compare.json has all)")
        rows = [rows[i] for i in sorted(worst)]
    for r in rows:
        tip = "—" if r["tip_error_mm"] is None else f"{r['tip_error_mm']:.4f}"
        lines.append(f"{r['q_mm']:9.4f} {r['rms_error_mm']:9.4f} {100 * r['rms_error_share_of_length']:7.3g} % "
                     f"{r['max_notch_error_mm']:13.4f} {tip:>9}")
    return "\n".join(lines)


def dumps_compare(result: dict) -> str:
    """compare.json's text: indented, one line per measured actuation (a long measurement stays
    quick to write and to read: json's indenting encoder is pure Python, 20 times slower)."""
    data = {k: v for k, v in result.items() if not k.startswith("_") and k != "results"}
    head = json.dumps(data, indent=2, allow_nan=False)
    rows = ",\n".join("    " + json.dumps(r, allow_nan=False) for r in result["results"])
    return head[:-2] + ',\n  "results": [\n' + rows + "\n  ]\n}\n"


def write_compare(resolved: Resolved, result: dict, out_dir: Path) -> Path:
    """Write compare.json and fig_compare.png into ``out_dir / <name>_compare`` atomically."""
    from cppr_fab.report.compare import figure_compare

    meas = result["_measured"]
    share = meas["share"]
    png = figure_compare(resolved, meas["q"], meas["bases"], meas["tips"], share * result["length_mm"], share,
                         result["frame"])
    dest = out_dir / f"{resolved.design.name}_compare"
    with StagingFolder(dest) as stage:
        stage.write("compare.json", dumps_compare(result).encode())
        stage.write("fig_compare.png", png)
        stage.commit()
    return dest

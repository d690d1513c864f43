"""``cppr-fab compare``: measured tracking points against the model, the paper's RMS shape error.

Reads a CSV of measured notch-base (and optionally tip) positions (:mod:`cppr_fab.app.tracking_io`),
solves the model at every measured q, and writes ``compare.json`` (per q: the RMS error in mm and
as a share of the robot length, every notch's distance, the tip's) and ``fig_compare.png`` into
``DIR/<name>_compare/`` all at once (a staging folder swapped in when complete).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from cppr_fab.app.output import StagingFolder
from cppr_fab.app.tracking_io import MeasurementError, read_measured_csv
from cppr_fab.model.design import Resolved
from cppr_fab.model.errors import Problem
from cppr_fab.model.tracking import rms_shape_error, tracking_points

__all__ = ["compare", "write_compare"]

DEFINITION = ("err = sqrt(sum_j |P_j - P^_j|^2 / n) / L over the n notch bases (paper Sec. IV-C); P_j measured, "
              "P^_j the model at the same q, L = centreline length from notch 1's base to the tip")


def compare(resolved: Resolved, csv_text: str, source: str, frame: str = "base") -> dict:
    """compare.json's content for a measurement whose x_mm, z_mm are in ``frame`` (docs/frames.md);
    MeasurementError naming the line and column of bad input."""
    d = resolved.design
    m = read_measured_csv(csv_text, d.notches.n, source)
    try:
        model = tracking_points(d, m.q, frame)
    except ValueError:  # find the q values the model cannot reach, each by its line
        problems = []
        for q, line in zip(m.q, m.rows):
            try:
                tracking_points(d, [q])
            except ValueError as e:
                problems.append(Problem(f"{source}: line {line}, column q_mm", str(e), float(q)))
        raise MeasurementError(problems or [Problem(f"{source}: column q_mm", "the model cannot be solved")]) from None
    n = d.notches.n
    pred = np.stack([model.x[:, :n], model.z[:, :n]], axis=-1)
    share = rms_shape_error(m.bases, pred, model.length)
    dist = np.linalg.norm(m.bases - pred, axis=2)
    tip_pred = np.column_stack([model.x[:, n], model.z[:, n]])
    tip_err = np.linalg.norm(m.tips - tip_pred, axis=1)
    results = []
    for k, q in enumerate(m.q):
        results.append({
            "q_mm": float(q), "line": m.rows[k],
            "rms_error_mm": float(share[k] * model.length), "rms_error_share_of_length": float(share[k]),
            "max_notch_error_mm": float(dist[k].max()), "notch_error_mm": [float(v) for v in dist[k]],
            "tip_error_mm": float(tip_err[k]) if np.isfinite(tip_err[k]) else None,
        })
    return {"name": d.name, "source": source, "frame": frame, "definition": DEFINITION, "length_mm": model.length,
            "notches": n, "results": results,
            "_measured": {"q": m.q, "bases": m.bases, "tips": m.tips, "share": share}}


def write_compare(resolved: Resolved, result: dict, out_dir: Path) -> Path:
    """Write compare.json and fig_compare.png into ``out_dir / <name>_compare`` atomically."""
    from cppr_fab.report.compare import figure_compare

    meas = result["_measured"]
    share = meas["share"]
    png = figure_compare(resolved, meas["q"], meas["bases"], meas["tips"], share * result["length_mm"], share,
                         result["frame"])
    data = {k: v for k, v in result.items() if not k.startswith("_")}
    dest = out_dir / f"{resolved.design.name}_compare"
    with StagingFolder(dest) as stage:
        stage.write("compare.json", (json.dumps(data, indent=2, allow_nan=False) + "\n").encode())
        stage.write("fig_compare.png", png)
        stage.commit()
    return dest

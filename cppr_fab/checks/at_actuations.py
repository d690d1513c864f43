"""What the checks say about actuations a user asks for (``cppr-fab simulate --q``).

Two things the model's own strain at q does not say: whether q lies inside the actuation range
the checks judged (:func:`cppr_fab.model.robot.actuation_range`; beyond it no check holds), and,
for a flat-cut table cut by a rotary laser, the strain of the part as it is made — radial walls
through the flat cuts' arcs, the reading C609 judges (:func:`.fabrication.laser_cut_strain`).
``strain_ok`` judges the reading the part is made with. Pure; no I/O.
"""

from __future__ import annotations

import numpy as np

from cppr_fab.checks.fabrication import laser_cut_pairs, laser_cut_strain
from cppr_fab.checks.rules import DEFAULT_SETTINGS, CheckSettings
from cppr_fab.model.cut_conversion import laser_cuts_radial_walls
from cppr_fab.model.design import Resolved
from cppr_fab.model.robot import actuation_range

__all__ = ["RANGE_TOL_MM", "judge_actuations", "flags", "notes"]

#: q within this of a range end counts as inside, mm: 1 µm, the step the tracking table rounds to
#: (a lab's actuator resolution), and below the 4 significant digits the range is printed with.
RANGE_TOL_MM = 1e-3


def judge_actuations(resolved: Resolved, q, peak_model, settings: CheckSettings = DEFAULT_SETTINGS) -> dict:
    """For actuations ``q`` (mm) and the model's peak edge strain there (``peak_model``, same
    length): the checked range, which strain reading is the made part's, and per q whether it lies
    in the range, the laser-cut part's peak strain (laser flat tables only, else None) and
    ``strain_ok`` (that reading ≤ ε_FS within the strain checks' tolerance). JSON-ready."""
    d = resolved.design
    q = np.asarray(q, dtype=float)
    lo, hi = sorted(actuation_range(resolved))
    laser = laser_cuts_radial_walls(d)
    made = laser_cut_strain(laser_cut_pairs(d), q).max(axis=1) if laser else np.asarray(peak_model, dtype=float)
    over = d.strain_design * (1 + settings.strain_rel_tol)
    rows = [{"in_range": bool(lo - RANGE_TOL_MM <= v <= hi + RANGE_TOL_MM),
             "peak_strain_laser_cut": float(e) if laser else None,
             "strain_ok": bool(e <= over)} for v, e in zip(q, made)]
    return {"q_range_mm": [float(lo), float(hi)],
            "strain_reading": ("laser-cut: radial walls through the flat cuts' arcs (check C609), as the rotary "
                               "laser makes the part" if laser else "the notch table's (the part is made as modelled)"),
            "rows": rows}


def flags(row: dict) -> str:
    """What a row of simulate's table is flagged with: over ε_FS, outside the checked range."""
    return ("" if row["strain_ok"] else "  > eps_FS") + ("" if row["in_range"] else "  outside the checked q range")


def notes(judged: dict, strain_design: float, rows: list[dict]) -> str:
    """The lines under simulate's table: ε_FS, which strain reading is judged, and the checked
    range when a q lies outside it."""
    lo, hi = judged["q_range_mm"]
    lines = [f"eps_FS = {100 * strain_design:.3g} %; strain: peak edge strain; > eps_FS judges "
             + ("the laser-cut column (the part as the rotary laser cuts it: radial walls, check C609)"
                if rows[0]["peak_strain_laser_cut"] is not None else "the strain column")]
    if not all(r["in_range"] for r in rows):
        lines.append(f"q outside the checked actuation range {lo:.4g} … {hi:.4g} mm: no check judged the design there")
    return "\n".join(lines)

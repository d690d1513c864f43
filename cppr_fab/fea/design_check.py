"""How far a design is from the beam model: FEA of its notch cells and the tip they predict.

For each chosen notch j, both tubes' cells (each tube's own section, cut size, E; the notch's h
and the design's c; the design's chord error) are solved at the default and the fine refinement.
The model's γ̄ and E·I of those notches are then replaced by γ_FEA (from the end faces) and
(EI)_FEA, and the kinematics (eqs 7–13) are solved again at the design's actuation q_design: the
tip moves by as much as the model's assumptions cost this design.

The cells are of the part as fabricated (:func:`fabricated_geometry`): printed tubes and radial
tables as their notch tables say; a flat-cut table cut on a rotary laser as the laser cuts it,
radial walls through each flat cut's outer-surface arc (:func:`cppr_fab.model.cut_conversion.
radial_equivalent`, check C609), compared with the beam model of that radial section. The laser's
notch-root fillets (``fillet_radius_mm``, 0.05 mm on Table I) are left out: they change a notch's
section area by (1 − π/4) r² per corner (~5e-4 mm², 1e-5 of Table I's) and lie below the cell's
element size (0.06 OD around the tube), so they move neither γ nor E·I; the peak strain at a
fillet root would need a local model of its own.

Two tips are given (issue 18 items 10–11): with the FEA values in the solved notches alone (the
others keep the beam model's), and with every notch's: an unsolved notch gets, per tube, the
solved notches' ratios γ_FEA/γ̄ and (EI)_FEA/EI interpolated linearly over the notch's cut size g
(depth of a flat cut, arc of a radial one), the nearest solved value beyond them (one solved notch:
its ratios everywhere). Over Table I's ten notches, interpolating between the shallowest and the
deepest cut (notches 6 and 10) predicts the other eight notches' (EI)_FEA/EI within 0.015; the
benchmark notch alone within 0.15. With every notch solved both tips coincide. The every-notch
values also give the tension at q_design and whether both tubes' stiffness scales alike (eq 7: if
every notch's E·I of both tubes scales by one factor, τ scales by it and the shape at a given q does
not change; eq 8 holds no stiffness).
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from cppr_fab.fea.analysis import CellStudy, analyse_cell
from cppr_fab.fea.cell import NotchCell
from cppr_fab.model import mechanics as mech
from cppr_fab.model.values import Design

__all__ = ["fabricated_geometry", "notch_cells", "substituted_pairs", "check_design", "ratio_over_cut", "every_notch",
           "GAMMA_WARN", "ALIKE_TOL"]

#: C508: |γ_FEA − γ̄| above this share of γ̄ warns (issue 13).
GAMMA_WARN = 0.05
#: both tubes' (EI)_FEA/EI in a notch count as equal within this share: the FEA's own mesh
#: convergence criterion (default against fine mesh, docs/fea-study.md), below which they cannot be told apart.
ALIKE_TOL = 0.01


def fabricated_geometry(design: Design) -> tuple[Design, str]:
    """The design whose cells are the fabricated part, and a sentence saying which it is."""
    from cppr_fab.model.cut_conversion import laser_cuts_radial_walls, radial_equivalent

    if laser_cuts_radial_walls(design):
        return radial_equivalent(design), ("as the rotary laser cuts it: radial walls through each flat cut's "
                                           "outer-surface arc (check C609), against the beam model of that section")
    made = "cut" if design.fabrication.method == "laser" else "printed"
    return design, f"as {made}: {design.cut} cuts of the notch table"


def notch_cells(design: Design, j: int) -> tuple[NotchCell, NotchCell]:
    """(outer, inner) cells of 0-based notch ``j``."""
    nt = design.notches
    row = nt.rows[j]
    make = lambda tube, g: NotchCell(tube.section, design.cut, g, row.h, nt.c, tube.E,  # noqa: E731
                                     chord_mm=design.chord_mm)
    return make(design.outer, row.g_outer), make(design.inner, row.g_inner)


def substituted_pairs(p: mech.NotchPairs, j: np.ndarray, gbar_o, gbar_i, EI_o, EI_i) -> mech.NotchPairs:
    """``p`` with γ̄ and E·I of notches ``j`` replaced (signed offsets and d recomputed, eqs 1–3)."""
    go, gi = p.gbar_o.copy(), p.gbar_i.copy()
    eo, ei = p.EI_o.copy(), p.EI_i.copy()
    go[j], gi[j], eo[j], ei[j] = gbar_o, gbar_i, EI_o, EI_i
    gamma_o, gamma_i = -p.sign * go, p.sign * gi
    return dataclasses.replace(p, gbar_o=go, gbar_i=gi, gamma_o=gamma_o, gamma_i=gamma_i,
                               d=gamma_i - gamma_o, EI_o=eo, EI_i=ei)


def ratio_over_cut(g_solved, r_solved, g) -> np.ndarray:
    """Ratios at cut sizes ``g`` (mm) from the solved notches' (cut size, ratio) pairs: linear in g
    between them, the nearest solved value beyond them; solved notches of equal g averaged."""
    gu, inv = np.unique(np.asarray(g_solved, float), return_inverse=True)
    ru = np.bincount(inv, weights=np.asarray(r_solved, float)) / np.bincount(inv)
    return np.interp(np.asarray(g, float), gu, ru)


def every_notch(design: Design, p: mech.NotchPairs, rows: list[dict], q: float) -> dict:
    """The FEA values carried to every notch (module docstring), the tip and the tension with them."""
    solved = np.array([r["notch"] - 1 for r in rows], dtype=int)
    n = design.notches.n
    ratios, values = {}, {}
    for tube, gbar, EI in (("outer", p.gbar_o, p.EI_o), ("inner", p.gbar_i, p.EI_i)):
        g = np.array([getattr(row, f"g_{tube}") for row in design.notches.rows])
        er = ratio_over_cut(g[solved], [r[tube]["EI_ratio"] for r in rows], g)
        cut = [k for k, r in enumerate(rows) if r[tube]["gamma_ratio"] is not None]
        gr = (ratio_over_cut(g[solved[cut]], [rows[k][tube]["gamma_ratio"] for k in cut], g) if cut
              else np.ones(n))  # an uncut tube: γ̄ = 0 = γ_FEA whatever the ratio
        gv, ev = gbar * gr, EI * er
        for k, j in enumerate(solved):  # the solved notches keep their own FEA numbers exactly
            gv[j], ev[j] = rows[k][tube]["default"]["gamma_ends"], rows[k][tube]["default"]["EI"]
        ratios[tube] = (ev / EI, np.where(gbar > 0, gv / np.where(gbar > 0, gbar, 1.0), 1.0))
        values[tube] = (gv, ev)
    every = np.arange(n)
    (go, eo), (gi, ei) = values["outer"], values["inner"]
    sub = substituted_pairs(p, every, go, gi, eo, ei)
    only_EI = substituted_pairs(p, every, p.gbar_o, p.gbar_i, eo, ei)
    only_gamma = substituted_pairs(p, every, go, gi, p.EI_o, p.EI_i)
    tip0 = _tip(p, q, design.tip_length)
    shift = lambda pp: float(np.hypot(*(_tip(pp, q, design.tip_length)[:2] - tip0[:2])))  # noqa: E731
    tip = _tip(sub, q, design.tip_length)
    tau0 = float(mech.solve_q(p, np.array([q])).tau[0])
    tau = float(mech.solve_q(sub, np.array([q])).tau[0])
    ro, ri = ratios["outer"][0], ratios["inner"][0]
    tube_gap = np.abs(ro - ri) / (0.5 * (ro + ri))
    return {
        "rule": ("solved notches: their own FEA values; the others: per tube the solved notches' ratios "
                 "interpolated linearly over the cut size g, the nearest solved value beyond them"),
        "notches": [{"notch": j + 1, "solved": bool(j in solved),
                     "outer": {"EI_ratio": float(ro[j]), "gamma_ratio": float(ratios["outer"][1][j])},
                     "inner": {"EI_ratio": float(ri[j]), "gamma_ratio": float(ratios["inner"][1][j])}}
                    for j in range(n)],
        "tip": {"x_mm": tip[0], "z_mm": tip[1], "theta_rad": tip[2]},
        "tip_shift_mm": float(np.hypot(*(tip[:2] - tip0[:2]))),
        "tip_shift_EI_only_mm": shift(only_EI),
        "tip_shift_gamma_only_mm": shift(only_gamma),
        "tau_model_N": tau0,
        "tau_N": tau,
        "tube_ratio_difference_max": float(tube_gap.max()),
        "tubes_alike": bool(tube_gap.max() <= ALIKE_TOL),
        "EI_ratio_range": [float(min(ro.min(), ri.min())), float(max(ro.max(), ri.max()))],
    }


def _tip(p: mech.NotchPairs, q: float, tip_length: float) -> np.ndarray:
    sh = mech.shape(p, mech.solve_q(p, np.array([q])), tip_length)
    return np.array([sh.x[0, -1], sh.z[0, -1], sh.theta[0, -1]])


def _cell_dict(st: CellStudy) -> dict:
    d = st.default.to_dict()
    return {"default": d, "fine": st.fine.to_dict() if st.fine else None,
            "relative_difference": st.differences()}


def check_design(design: Design, q: float, notches: list[int], *, fine: bool = True, progress=None,
                 mapper=None) -> dict:
    """FEA of the 0-based ``notches`` of a notch-table design and the tip at actuation ``q`` (mm).

    Returns a JSON-ready dict: per notch both tubes' cell results (both refinements and their
    relative differences), γ_FEA/γ̄ (None for an uncut tube) and (EI)_FEA/EI per tube, the C508
    flag; the model's tip against the tip with the solved notches' FEA values substituted (x, z mm;
    θ rad; ``tip_fea_notches``: which, 1-based), and ``every_notch``: the FEA values carried to
    every notch (module docstring), its tip, the tension τ at q (N) by the model and with them,
    and whether both tubes' stiffness ratios agree in every notch (within :data:`ALIKE_TOL`).

    ``mapper(fn, cells) -> [fn(cell) for cell in cells]``: solves the distinct cells, e.g. each as a
    task on a cluster (the results are the same numbers wherever they are computed); without it
    they are solved here one by one, ``progress`` called before each notch's tube.
    """
    design, geometry = fabricated_geometry(design)
    p = mech.notch_pairs(design)
    rows = []
    solved: dict[NotchCell, CellStudy] = {}  # notches of equal h, g and tube share one cell
    if mapper is not None:
        distinct = list(dict.fromkeys(c for j in notches for c in notch_cells(design, j)))
        solved = dict(zip(distinct, mapper(functools.partial(analyse_cell, fine=fine), distinct)))
    for j in notches:
        res = {}
        for tube, cell in zip(("outer", "inner"), notch_cells(design, j)):
            if progress and mapper is None:
                progress(f"notch {j + 1} {tube} tube")
            if cell not in solved:
                solved[cell] = analyse_cell(cell, fine=fine)
            st = solved[cell]
            r = st.default
            # an uncut inner notch (g_inner = 0) has γ̄ = 0 and, by symmetry, γ_FEA = 0: no ratio
            cut = cell.g > 0
            res[tube] = {**_cell_dict(st), "gamma_ratio": r.gamma_ends / r.gamma_model if cut else None,
                         "EI_ratio": r.EI / r.EI_model,
                         "gamma_off": bool(cut and abs(r.gamma_ends - r.gamma_model) > GAMMA_WARN * r.gamma_model)}
        rows.append({"notch": j + 1, **res})
    idx = np.array(notches, dtype=int)
    sub = substituted_pairs(
        p, idx,
        [r["outer"]["default"]["gamma_ends"] for r in rows], [r["inner"]["default"]["gamma_ends"] for r in rows],
        [r["outer"]["default"]["EI"] for r in rows], [r["inner"]["default"]["EI"] for r in rows])
    tip_model, tip_fea = _tip(p, q, design.tip_length), _tip(sub, q, design.tip_length)
    return {
        "q_mm": q,
        "geometry": geometry,
        "notches": rows,
        "tip_model": {"x_mm": tip_model[0], "z_mm": tip_model[1], "theta_rad": tip_model[2]},
        "tip_fea": {"x_mm": tip_fea[0], "z_mm": tip_fea[1], "theta_rad": tip_fea[2]},
        "tip_shift_mm": float(np.hypot(*(tip_fea[:2] - tip_model[:2]))),
        "tip_fea_notches": [r["notch"] for r in rows],
        "every_notch": every_notch(design, p, rows, q),
    }

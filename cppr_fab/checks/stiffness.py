"""The build's stiffness summary of a tube pair (report.json ``stiffness``, report.md, fig_stiffness).

* At q = 0 and at the design point: the 6 × 6 tip compliance and the principal translational
  stiffnesses with their directions (:func:`cppr_fab.model.compliance.compliance`, base frame).
* Tip deflection against load along the tip frame's x, y and z at q = 0 (the figure): loaded solves
  (:func:`cppr_fab.model.response.respond`) at even steps from zero up to 1.25 × the load that
  the linear response says brings the peak strain to ε_FS, each started from the last one, and the
  load at which the peak strain reaches ε_FS (the capacity's warning limit along that axis).
  ``cppr-fab stiffness`` gives the capacity to every limit (ε_max, buckling, closure, equilibrium).

Units: mm, N, N/mm; strain dimensionless.
"""

from __future__ import annotations

import numpy as np

from cppr_fab.model import compliance as cp
from cppr_fab.model import loads as ld
from cppr_fab.model import response as rsp
from cppr_fab.model import statics as stx
from cppr_fab.model.design import Resolved

__all__ = ["AXES", "deflection_curves", "stiffness_summary"]

#: load steps of each deflection curve
STEPS = 6
AXES = ("x", "y", "z")


def stiffness_at(resolved: Resolved, q: float) -> dict:
    """Compliance and principal stiffnesses of the unloaded pair at actuation ``q`` (mm)."""
    d = resolved.design
    st = stx.solve(stx.chain(d, q), ld.LoadCase())
    K = cp.compliance(st, d)
    return {"q_mm": float(q), "compliance": K.C.tolist(),
            "principal_stiffness_N_mm": [float(v) for v in K.k_principal],
            "principal_directions": K.directions.T.tolist()}


def deflection_curves(resolved: Resolved, q: float = 0.0) -> dict:
    """Tip deflection (mm, along the load) and peak strain — the capacity's own measure, bending plus
    axial (:func:`cppr_fab.checks.load_capacity.ratios`) — against a tip force along each tip-frame
    axis at ``q``; ``strain_design_N``: the load at which it reaches ε_FS, root-found between the two
    steps around the crossing (None past the range, or when the equilibrium is lost before it)."""
    from scipy.optimize import brentq

    from cppr_fab.checks.load_capacity import ratios

    d = resolved.design
    ch = stx.chain(d, q)
    st0 = stx.solve(ch, ld.LoadCase())
    C = cp.compliance(st0, d).C
    eps = d.strain_design

    def solve(f, u, start=None):
        r = rsp.respond(d, ch, ld.LoadCase(points=(ld.PointLoad(force=tuple(f * u)),)), start=start)
        return r, ratios(d, ch, r)["strain_design"] * eps

    out = {}
    for name, u in cp.tip_axes(float(st0.tip[2])).items():
        probe = 1e-3 / max(float(np.abs(C[:3, :3] @ u).max()), 1e-12)  # a load moving the tip ~1 µm
        base = solve(0.0, u)[1]
        rise = solve(probe, u)[1] - base
        top = 1.25 * (eps - base) / rise * probe if rise > 0 else 100.0 * probe
        loads, defl, strain, states = [0.0], [0.0], [base], [None]
        for f in np.linspace(0.0, top, STEPS + 1)[1:]:
            try:
                r, peak = solve(float(f), u, states[-1])
            except stx.EquilibriumLost:
                break
            loads.append(float(f))
            defl.append(float(r.deflection @ u))
            strain.append(peak)
            states.append(r.state)
        cross = None
        for k in range(1, len(loads)):
            if strain[k - 1] < eps <= strain[k]:
                cross = brentq(lambda f: solve(f, u, states[k - 1])[1] - eps, loads[k - 1], loads[k], xtol=1e-9,
                               rtol=1e-5)
                break
        out[name] = {"direction": u.tolist(), "load_N": loads, "deflection_mm": defl, "peak_strain": strain,
                     "strain_design_N": cross}
    return {"q_mm": float(q), "strain_design": eps, "axes": out}


def stiffness_summary(resolved: Resolved, curves: bool) -> dict:
    """report.json's ``stiffness``: at q = 0 and the design point, and (``curves``) the deflection
    curves at q = 0 that fig_stiffness draws."""
    qs = list(dict.fromkeys([0.0, float(resolved.q)]))
    out = {"frame": "base: origin at the outer tube's proximal end, z the unactuated axis, x the bending direction",
           "units": {"compliance": "rows x y z (mm) and rx ry rz (rad); columns Fx Fy Fz (N) and Mx My Mz (N·mm)",
                     "stiffness": "N/mm"},
           "elements_per_notch": stx.DEFAULT_K, "at": [stiffness_at(resolved, q) for q in qs],
           "capacity": "cppr-fab stiffness DESIGN --q Q gives the load capacity along ±x, ±y, ±z of the tip frame"}
    if curves:
        out["deflection"] = deflection_curves(resolved, 0.0)
    return out


#: workspace samples at which a robot's tip stiffness is evaluated in its build (evenly through the
#: workspace's own quasi-random sequence: 16 linear solves, ~0.2 s)
ROBOT_SAMPLES = 16


def robot_stiffness_summary(rr, joints) -> dict:
    """report.json ``stiffness`` of a robot: the principal translational tip stiffnesses (N/mm,
    softest first, :func:`cppr_fab.model.robot_statics.robot_compliance`, linear about each unloaded
    pose) at :data:`ROBOT_SAMPLES` of the workspace's joint sets, and the softest among them."""
    from cppr_fab.model import robot_statics as rs

    m = joints.z0.shape[0]
    idx = np.unique(np.linspace(0, m - 1, min(ROBOT_SAMPLES, m)).round().astype(int))
    rows = []
    for i in idx:
        C = rs.robot_compliance(rr, float(joints.z0[i]), joints.q[i], joints.theta[i])
        K = cp.principal(C)
        rows.append({"z0_mm": float(joints.z0[i]), "q_mm": joints.q[i].tolist(), "theta_rad": joints.theta[i].tolist(),
                     "principal_stiffness_N_mm": [float(v) for v in K.k_principal],
                     "softest_direction": K.directions[:, 0].tolist()})
    soft = np.array([r["principal_stiffness_N_mm"][0] for r in rows])
    return {"of": f"{len(rows)} of the workspace's joint sets, evenly through its sample sequence",
            "frame": "base: origin at the outer tube's proximal end of segment 1 at z0 = 0",
            "model": "linear about each unloaded pose (model.robot_statics)",
            "softest_N_mm": {"min": float(soft.min()), "median": float(np.median(soft)), "max": float(soft.max())},
            "softest_at": rows[int(np.argmin(soft))], "samples": rows}

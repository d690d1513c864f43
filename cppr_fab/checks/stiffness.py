"""The build's stiffness summary of a tube pair (report.json ``stiffness``, report.md, fig_stiffness).

* At q = 0 and at the design point: the 6 × 6 tip compliance and the principal translational
  stiffnesses with their directions (:func:`cppr_fab.model.compliance.compliance`, base frame), and
  the load capacity along ±x, ±y, ±z of the tip frame to every limit (ε_FS, ε_max, buckling,
  closure, equilibrium; :func:`cppr_fab.checks.load_capacity.tip_frame_capacities`, the numbers
  ``cppr-fab stiffness`` prints).
* Tip deflection against load along the tip frame's x, y and z at q = 0 (the figure): loaded
  equilibria on the capacity's own load paths at even steps from zero up to 1.25 × the load at which
  the peak strain reaches ε_FS (the capacity's warning limit along that axis, marked).

Units: mm, N, N/mm; strain dimensionless.
"""

from __future__ import annotations

import numpy as np

from cppr_fab.checks import load_capacity as lc
from cppr_fab.model import compliance as cp
from cppr_fab.model import loads as ld
from cppr_fab.model import statics as stx
from cppr_fab.model.design import Resolved

__all__ = ["AXES", "stiffness_at", "stiffness_summary"]

#: load steps of each deflection curve
STEPS = 6
AXES = ("x", "y", "z")


def stiffness_at(resolved: Resolved, q: float, curves: bool = False) -> dict:
    """Compliance, principal stiffnesses and tip-frame capacities of the pair at actuation ``q``
    (mm); with ``curves`` also ``deflection`` (the figure's curves, see module docstring)."""
    d = resolved.design
    ch = stx.chain(d, q)
    st = stx.solve(ch, ld.LoadCase())
    K = cp.compliance(st, d)
    caps, defl = lc.tip_frame_capacities(d, ch, curve_steps=STEPS if curves else 0)
    out = {"q_mm": float(q), "compliance": K.C.tolist(),
           "principal_stiffness_N_mm": [float(v) for v in K.k_principal],
           "principal_directions": K.directions.T.tolist(), "capacity": caps}
    if curves:
        warn = {c["direction"][1]: c["warn_N"] for c in caps if c["direction"][0] == "+"}
        out["deflection"] = {"q_mm": float(q), "strain_design": d.strain_design,
                             "axes": {a: dict(c, strain_design_N=warn[a]) for a, c in defl.items()}}
    return out


def stiffness_summary(resolved: Resolved, curves: bool) -> dict:
    """report.json's ``stiffness``: at q = 0 and the design point, and (``curves``) the deflection
    curves at q = 0 that fig_stiffness draws."""
    qs = list(dict.fromkeys([0.0, float(resolved.q)]))
    at = [stiffness_at(resolved, q, curves=curves and q == 0.0) for q in qs]
    out = {"frame": "base: origin at the outer tube's proximal end, z the unactuated axis, x the bending direction",
           "units": {"compliance": "rows x y z (mm) and rx ry rz (rad); columns Fx Fy Fz (N) and Mx My Mz (N·mm)",
                     "stiffness": "N/mm", "capacity": "N of tip force along the tip-frame direction"},
           "elements_per_notch": stx.DEFAULT_K, "capacity_rtol": lc.RTOL,
           "capacity_limits": {"strain_design": "peak strain (bending and axial) at ε_FS: warning",
                               "strain_max": "peak strain at ε_max: failure",
                               "buckling": "a compressed notch at Euler's π²E·I_min/h²: failure",
                               "closure": "a notch opening closes: failure",
                               "stability": "the pair buckles as a whole in plane (the last stable load): failure",
                               "equilibrium": "no static state beyond this load (the last that converged): failure"},
           "at": []}
    for a in at:
        defl = a.pop("deflection", None)
        if defl is not None:
            out["deflection"] = defl
        out["at"].append(a)
    return out


#: workspace samples at which a robot's tip stiffness is evaluated in its build (evenly through the
#: workspace's own quasi-random sequence: 16 linear solves, ~0.2 s)
ROBOT_SAMPLES = 16


def robot_samples(joints) -> list[int]:
    """Indices of the :data:`ROBOT_SAMPLES` joint sets, evenly through the workspace's sequence (the
    stiffness section's and the robot load checks', checks.robot_load_cases)."""
    m = joints.z0.shape[0]
    return [int(i) for i in np.unique(np.linspace(0, m - 1, min(ROBOT_SAMPLES, m)).round().astype(int))]


def robot_stiffness_summary(rr, joints) -> dict:
    """report.json ``stiffness`` of a robot: the principal translational tip stiffnesses (N/mm,
    softest first, :func:`cppr_fab.model.robot_statics.robot_compliance`, linear about each unloaded
    pose) at :data:`ROBOT_SAMPLES` of the workspace's joint sets, and the softest among them."""
    from cppr_fab.model import robot_statics as rs

    rows = []
    for i in robot_samples(joints):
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

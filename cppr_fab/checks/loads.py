"""Rules 8xx, the robot under the design file's load cases and requirements (docs/loads.md).

For every load case (``design.extras["loads"]``) the loaded segment (:mod:`cppr_fab.model.response`)
is solved at the ends of the actuation range and at q = 0 when inside it (the strain, closure and
compression are largest at the ends or under the load alone), and judged by the limits of
:func:`checks.load_capacity.ratios`:

* C801 strain: the peak strain (bending in and out of plane plus axial) ≤ ε_FS (warn), ≤ ε_max (fail);
* C802 buckling: every compressed notch below Euler's π² E I_min / h² with the loaded forces (fail);
* C803 closure: no notch opening closes (fail; warn above the closure setting);
* C804 equilibrium: the loaded solve finds a static state (fail).

``design.extras["requirements"]``: C805 the smallest principal translational tip stiffness at
q = 0 and at the design point ≥ ``min_tip_stiffness_N_mm`` (fail); C806 the smallest capacity along
±x, ±y, ±z of the tip frame at q = 0 ≥ ``min_capacity_N`` (fail).
"""

from __future__ import annotations

import numpy as np

from typing import TYPE_CHECKING

from cppr_fab.checks.actuation import Sweep
from cppr_fab.checks.rules import Check, CheckSettings, fmt, result
from cppr_fab.model.design import Resolved

if TYPE_CHECKING:
    from cppr_fab.model import loads as ld

#: elements per notch in the load-case checks: the peak strain then lies within 0.16 % and the tip
#: within 0.02 % of the deflection of the converged values (docs/loads.md, convergence table), at a
#: third of the default's cost
CHECK_K = 2


def _qs(sw: Sweep) -> list[float]:
    qs = [sw.q_lo, sw.q_hi]
    if sw.q_lo < 0.0 < sw.q_hi:
        qs.insert(1, 0.0)
    p = sw.pairs
    return [q for q in dict.fromkeys(qs) if not (q < 0 and p.n < 2)]


def _case_checks(d, case: ld.LoadCase, chains, st: CheckSettings) -> list[Check]:
    from cppr_fab.checks import load_capacity as lc
    from cppr_fab.model import response as rsp
    from cppr_fab.model import statics as stx

    worst, lost = {}, []
    for q, ch in chains:
        try:
            r = rsp.respond(d, ch, case)
        except stx.EquilibriumLost as e:
            lost.append((q, e.fraction))
            continue
        for k, v in lc.ratios(d, ch, r).items():
            if k not in worst or v > worst[k][0]:
                worst[k] = (v, q, float(r.strain.max()))
    name = case.name or "load case"
    out = []
    if "strain_max" in worst:
        v, q, peak = worst["strain_max"]
        vd = worst["strain_design"][0]
        status = "fail" if v > 1 + st.strain_rel_tol else ("warn" if vd > 1 + st.strain_rel_tol else "pass")
        peak_all = vd * d.strain_design
        out.append(result("C801", status, None, peak_all, d.strain_design,
                          f"{name}: peak strain {100 * peak_all:.3g} % (bending and axial) at q = {fmt(q)} mm vs "
                          f"ε_FS = {100 * d.strain_design:.3g} % (warn) and ε_max (fail, {fmt(v)} of it)",
                          load_case=name, q_mm=q))
        v, q, _ = worst["buckling"]
        out.append(result("C802", "fail" if v >= 1 else "pass", None, v, 1.0,
                          f"{name}: largest notch compression {fmt(v)} of Euler's π²E·I_min/h² at q = {fmt(q)} mm",
                          load_case=name, q_mm=q))
        v, q, _ = worst["closure"]
        status = "fail" if v >= 1 else ("warn" if v >= st.closure_warn else "pass")
        out.append(result("C803", status, None, v, 1.0, f"{name}: notch openings close to {fmt(v)} of closure "
                          f"(1 = closed) at q = {fmt(q)} mm", load_case=name, q_mm=q))
    msg = (f"{name}: a static state at every q checked" if not lost else
           f"{name}: no static equilibrium at q = {', '.join(fmt(q) for q, _ in lost)} mm (converged to "
           f"{', '.join(f'{100 * f:.3g} %' for _, f in lost)} of the load)")
    out.append(result("C804", "fail" if lost else "pass", None, float(len(lost)), 0.0, msg, load_case=name))
    return out


def run(resolved: Resolved, sw: Sweep, st: CheckSettings) -> list[Check]:
    """C801–C806 in code order (load cases in file order within a code); none without loads/requirements."""
    d = resolved.design
    cases = d.extras.get("loads", ())
    req = d.extras.get("requirements", {})
    if not cases and not req:
        return []
    # the loaded solve's modules only for a design that has loads (check and build of the rest skip them)
    from cppr_fab.checks import load_capacity as lc
    from cppr_fab.model import compliance as cp
    from cppr_fab.model import loads as ld
    from cppr_fab.model import statics as stx

    chains = [(q, stx.chain(d, q, k=CHECK_K)) for q in _qs(sw)]
    out = [c for case in cases for c in _case_checks(d, case, chains, st)]
    if "min_tip_stiffness_N_mm" in req:
        need = float(req["min_tip_stiffness_N_mm"])
        ks = []
        for q in dict.fromkeys([0.0, float(resolved.q)]):
            ch = stx.chain(d, q)
            ks.append((float(cp.compliance(stx.solve(ch, ld.LoadCase()), d).k_principal[0]), q))
        k, q = min(ks)
        out.append(result("C805", "fail" if k < need else "pass", None, k, need,
                          f"smallest principal tip stiffness {fmt(k)} N/mm at q = {fmt(q)} mm vs the required "
                          f"{fmt(need)} N/mm", q_mm=q))
    if "min_capacity_N" in req:
        need = float(req["min_capacity_N"])
        rows = lc.tip_frame_capacities(d, stx.chain(d, 0.0))[0]
        caps = [(np.inf if c["fail_N"] is None else c["fail_N"], c["direction"], c["governing"]) for c in rows]
        v, where, gov = min(caps)
        out.append(result("C806", "fail" if v < need else "pass", None, v if np.isfinite(v) else lc.F_CAP, need,
                          f"smallest load capacity {fmt(v)} N along {where} at q = 0 ({gov or 'none reached'}) vs "
                          f"the required {fmt(need)} N", direction=where))
    return sorted(out, key=lambda c: c.code)

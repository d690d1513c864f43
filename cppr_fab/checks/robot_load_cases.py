"""Rules 801–805 of a robot of several segments under its file's load cases and requirements
(docs/loads.md, "Robot files").

Every load case (``robot.extras["loads"]``, robot base frame) is solved by the nonlinear robot
statics (:func:`cppr_fab.model.robot_response.respond_many`: every pair's loaded in-plane state,
its τ, the out-of-plane bending and the twist; every case at every sample in one stacked solve,
:mod:`cppr_fab.model.robot_batch`) at the robot's joint samples — the ones its build's
stiffness section uses (:func:`checks.stiffness.robot_samples`) — and every notch of every segment
is judged by that segment's own limits, :func:`checks.load_capacity.notch_ratios` (the same
definitions as the single pair's C801–C803 and the capacity):

* C801 strain: peak strain (bending in and out of plane plus axial) ≤ ε_FS (warn), ≤ ε_max (fail);
* C802 buckling: every compressed notch below Euler's π² E I_min / h² (fail);
* C803 closure: no notch opening closes (fail; warn above the closure setting);
* C804 equilibrium: a static state at every sample (fail).

One result per code and case: the worst over samples, segments and notches, naming that sample
(its joints), segment and notch, and how many samples fail. ``requirements``: C805 the softest
principal translational tip stiffness (:func:`model.robot_statics.robot_compliance`, linear about
the unloaded pose) over the samples ≥ ``min_tip_stiffness_N_mm``. ``min_capacity_N`` is refused for
robots of more than one segment when the file is read (the capacity costs seconds per joint set).
"""

from __future__ import annotations

import math

from typing import TYPE_CHECKING

import numpy as np

from cppr_fab.checks.loads import CHECK_K
from cppr_fab.checks.rules import Check, CheckSettings, DEFAULT_SETTINGS, fmt, result
from cppr_fab.model.errors import DesignError, Problem

if TYPE_CHECKING:  # the loaded robot solve is imported where it runs: a robot without loads never loads it
    from cppr_fab.model import robot_loads as rl
    from cppr_fab.model import robot_response as rresp


def where(j) -> str:
    """A joint sample as the messages name it: z0 and q in mm, θ in degrees."""
    z0, q, th = j
    return (f"z0 = {fmt(z0)} mm, q = " + ", ".join(fmt(v) for v in q) + " mm, θ = "
            + ", ".join(fmt(math.degrees(v)) for v in th) + "°")


def joint_keys(j) -> dict:
    """A joint sample as scalar check extras: z0_mm, q1_mm…, theta1_rad…"""
    z0, q, th = j
    return {"z0_mm": float(z0), **{f"q{k + 1}_mm": float(v) for k, v in enumerate(q)},
            **{f"theta{k + 1}_rad": float(v) for k, v in enumerate(th)}}


def sample_ratios(su: rl.Setup, r: rresp.Response) -> list[dict]:
    """Per segment the per-notch ratios (n_k,) of :func:`checks.load_capacity.notch_ratios`, each with
    the segment's own design."""
    from cppr_fab.checks import load_capacity as lc

    out = []
    for seg, st, ch, eps in zip(su.rr.segments, r.states, su.chains, r.strain):
        v = lc.notch_ratios(seg.design, ch, st.kappa_o[None], st.kappa[None], [st.tau], st.N[None], eps[None])
        out.append({k: a[0] for k, a in v.items()})
    return out


def _worst(per: list, key: str):
    """(ratio, sample index, segment 1-based, notch 1-based) of the largest ``key`` ratio."""
    best = (-np.inf, 0, 1, 1)
    for i, segs in per:
        for k, v in enumerate(segs):
            j = int(np.argmax(v[key]))
            if v[key][j] > best[0]:
                best = (float(v[key][j]), i, k + 1, j + 1)
    return best


def _case(rr, case, setups, responses, samples, st: CheckSettings) -> list[Check]:
    """C801–C804 of one case from its response at every sample (None: no static state)."""
    per = [(i, sample_ratios(su, r)) for i, (su, r) in enumerate(zip(setups, responses)) if r is not None]
    lost = [i for i, r in enumerate(responses) if r is None]
    name = case.name or "load case"
    n = len(setups)
    out = []

    def line(code, status, ratio, limit, key, text, i, seg, notch):
        fails = sum(any(float(v[key].max()) >= 1 for v in segs) for _, segs in per)
        return result(code, status, notch, ratio, limit, f"{name}: {text} at sample "
                      f"{i + 1} of {n} ({where(samples[i])}); {fails} of {n} samples reach the limit",
                      load_case=name, segment=seg, sample=i + 1, **joint_keys(samples[i]))

    if per:
        vm, im, km, jm = _worst(per, "strain_max")
        vd, idd, kd, jd = _worst(per, "strain_design")
        tol = 1 + st.strain_rel_tol
        status = "fail" if vm > tol else ("warn" if vd > tol else "pass")
        v, i, k, j, key = (vm, im, km, jm, "strain_max") if status == "fail" else (vd, idd, kd, jd, "strain_design")
        eps_fs = rr.segments[k - 1].design.strain_design
        peak = dict(per)[i][k - 1]["strain_design"][j - 1] * eps_fs
        out.append(line("C801", status, v, 1.0, key, f"peak strain {100 * peak:.3g} % (bending and axial), "
                        f"{fmt(v)} of {'ε_max' if key == 'strain_max' else 'ε_FS'}", i, k, j))
        v, i, k, j = _worst(per, "buckling")
        out.append(line("C802", "fail" if v >= 1 else "pass", v, 1.0, "buckling",
                        f"compression {fmt(v)} of Euler's π²E·I_min/h²", i, k, j))
        v, i, k, j = _worst(per, "closure")
        status = "fail" if v >= 1 else ("warn" if v >= st.closure_warn else "pass")
        out.append(line("C803", status, v, 1.0, "closure", f"opening closes to {fmt(v)} of closure (1 = closed)",
                        i, k, j))
    msg = (f"{name}: a static state at every one of the {n} joint samples" if not lost else
           f"{name}: no static equilibrium at sample " + "; ".join(f"{i + 1} ({where(samples[i])})" for i in lost))
    out.append(result("C804", "fail" if lost else "pass", None, float(len(lost)), 0.0, msg, load_case=name))
    return out


def arc_problems(cases, length: float) -> list[Problem]:
    """``loads[k].at_mm`` beyond a robot (or pair) of ``length`` mm (its last segment's outer tube)."""
    return [Problem(f"loads[{k}].at_mm", f"the arc length is outside the robot: 0 ≤ at_mm ≤ {length:.6g} mm (its "
                    "last segment's length)", p.s)
            for k, c in enumerate(cases) for p in c.points if p.s is not None and not 0.0 <= p.s <= length]


def samples_of(joints) -> list[tuple]:
    """The joint sets (z0, q, θ) of :func:`checks.stiffness.robot_samples` of a workspace's ``joints``."""
    from cppr_fab.checks.stiffness import robot_samples

    return [(float(joints.z0[i]), joints.q[i].copy(), joints.theta[i].copy()) for i in robot_samples(joints)]


def label(c):
    """Where a robot-level check's line points (a :class:`Check` or its dict): the segment a C80x
    result names, else "robot"."""
    code, extra = (c.code, dict(c.extra)) if isinstance(c, Check) else (c["code"], c.get("extra", {}))
    seg = extra.get("segment")
    return int(seg) if code.startswith("C80") and seg is not None else "robot"


def run(rr, samples, st: CheckSettings = DEFAULT_SETTINGS) -> list[Check]:
    """C801–C805 of robot ``rr`` (code order, load cases in file order within a code) at ``samples``:
    a list of joint sets (z0 mm, q (K,) mm, θ (K,) rad). None without loads/requirements. Raises
    DesignError for an ``at_mm`` beyond the robot."""
    cases = rr.robot.extras.get("loads", ())
    req = rr.robot.extras.get("requirements", {})
    if not cases and not req:
        return []
    bad = arc_problems(cases, rr.segments[-1].design.outer_length)
    if bad:
        raise DesignError(bad)
    from cppr_fab.model import compliance as cp
    from cppr_fab.model import robot_loads as rl
    from cppr_fab.model import robot_response as rresp
    from cppr_fab.model import robot_statics as rs

    out: list[Check] = []
    if cases:
        setups = rl.setups(rr, samples, k=CHECK_K)
        # every case at every sample solves together (model.robot_batch)
        got = rresp.respond_many(setups, cases)
        out += [c for k, case in enumerate(cases) for c in _case(rr, case, setups, [g[k] for g in got], samples, st)]
    if "min_tip_stiffness_N_mm" in req:
        need = float(req["min_tip_stiffness_N_mm"])
        ks = [float(cp.principal(rs.robot_compliance(rr, z0, q, th)).k_principal[0]) for z0, q, th in samples]
        i = int(np.argmin(ks))
        out.append(result("C805", "fail" if ks[i] < need else "pass", None, ks[i], need,
                          f"softest principal tip stiffness {fmt(ks[i])} N/mm at sample {i + 1} of {len(samples)} "
                          f"({where(samples[i])}) vs the required {fmt(need)} N/mm", sample=i + 1,
                          **joint_keys(samples[i])))
    return sorted(out, key=lambda c: c.code)

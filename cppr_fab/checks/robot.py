"""Checks across the segments of a robot (7xx): nesting, lumen, notch overlap and transmissions.

Each segment is also checked on its own by every single-segment rule (:func:`run_robot_checks`
runs :func:`cppr_fab.checks.run_checks` on it). The rules here need the whole robot:

* C701 nested fit: segment k + 1's outer tube inside segment k's inner bore, gap > 0 (fail), and
  in the laser/print clearance window of segment k (warn outside);
* C702 open lumen: the innermost bore against ``lumen_min_mm`` (fail below; pass reports it);
* C703 notch overlap: segment k + 1's first notch lies beyond segment k's tip (the end of its outer
  tube, b_k + Σ(h + c) + tip_length), so the asymmetric notches of different segments never share
  a stretch (the paper's condition for independent motion, Sec. V);
* C704 transmission coverage: segment k's pattern spans every earlier segment's bending region on
  both tubes over its own actuation range (the inner tube slides by −q), and ends before its own
  first notch;
* C705 transmission strain: peak strain at the largest curvature of the segments it runs through
  ≤ its limit (warn above it, fail above the material's ε_max);
* C706 transmission buckling: each transmission notch under its segment's largest compressive
  tension as a pinned-pinned column of length h: τ ≤ π² E I_min / h² (fail);
* C707 transmission stress: axial stress τ/A below the compressive limit (fail); the bending
  strain is C705's.
Pure; no I/O.
"""

from __future__ import annotations

import math

from cppr_fab.checks.buckling import compressive_limit
from cppr_fab.checks.rules import DEFAULT_SETTINGS, Check, CheckSettings, fmt, pct, result
from cppr_fab.model import mechanics as mech
from cppr_fab.model import transmission as tx
from cppr_fab.model.robot import ResolvedRobot, transmission_strain


def _nested(rr: ResolvedRobot) -> list[Check]:
    out = []
    for k in range(1, rr.m):
        a, b = rr.segments[k - 1].design, rr.segments[k].design
        gap = a.inner.section.inner_half_extent - b.outer.section.half_extent
        win = a.extras.get("clearance_mm", {"min": 0.05, "max": None})
        lo, hi = win.get("min"), win.get("max")
        if gap <= 0:
            status, msg = "fail", f"segment {k + 1}'s outer tube does not fit segment {k}'s inner bore (gap {fmt(gap)} mm)"
        elif (lo is not None and gap < lo) or (hi is not None and gap > hi):
            status, msg = "warn", (f"radial gap {fmt(gap)} mm between segment {k}'s inner and segment {k + 1}'s outer "
                                   f"tube is outside the window [{fmt(lo or 0)}, {'∞' if hi is None else fmt(hi)}] mm")
        else:
            status, msg = "pass", f"segment {k + 1} nests in segment {k} with a radial gap of {fmt(gap)} mm"
        out.append(result("C701", status, None, gap, 0.0, msg, segment=k + 1))
    return out


def lumen(rr: ResolvedRobot) -> float:
    """Open lumen: the bore diameter (twice the half extent) of the innermost tube, mm."""
    return 2 * rr.segments[-1].design.inner.section.inner_half_extent


def _lumen(rr: ResolvedRobot) -> list[Check]:
    d, need = lumen(rr), rr.robot.lumen_min
    if need is None:
        return [result("C702", "pass", None, d, None, f"open lumen {fmt(d)} mm (no lumen_min_mm given)")]
    ok = d >= need
    return [result("C702", "pass" if ok else "fail", None, d, need,
                   f"open lumen {fmt(d)} mm {'≥' if ok else '<'} lumen_min_mm {fmt(need)} mm")]


def _overlap(rr: ResolvedRobot) -> list[Check]:
    out = []
    for k in range(1, rr.m):
        a, b = rr.segments[k - 1], rr.segments[k]
        tip = a.bend_end + a.design.tip_length
        ok = b.bend_start >= tip
        out.append(result("C703", "pass" if ok else "fail", None, b.bend_start, tip,
                          f"segment {k + 1}'s first notch at {fmt(b.bend_start)} mm {'lies beyond' if ok else 'is inside'} "
                          f"segment {k}'s tip at {fmt(tip)} mm" + ("" if ok else ": their asymmetric notches overlap"),
                          segment=k + 1))
    return out


def _cover(rr: ResolvedRobot) -> list[Check]:
    out = []
    for k in range(1, rr.m):
        s = rr.segments[k]
        pat = s.pattern
        need_lo = min(e.bend_start for e in rr.segments[:k])
        need_hi = max(e.bend_end for e in rr.segments[:k])
        qlo, qhi = s.q_range
        # outer tube fixed; the inner tube's pattern moves by −q: it must cover at both ends of the range
        lo_ok = pat.s_start <= need_lo + min(0.0, qlo)
        hi_ok = pat.s_end >= need_hi + max(0.0, qhi)
        own_ok = pat.s_end + max(0.0, -qlo) <= s.bend_start
        ok = lo_ok and hi_ok and own_ok
        bits = []
        if not (lo_ok and hi_ok):
            bits.append(f"spans [{fmt(pat.s_start)}, {fmt(pat.s_end)}] mm but must cover [{fmt(need_lo + min(0.0, qlo))}, "
                        f"{fmt(need_hi + max(0.0, qhi))}] mm (the bending regions, widened by the inner tube's slide q ∈ "
                        f"[{fmt(qlo)}, {fmt(qhi)}] mm)")
        if not own_ok:
            bits.append(f"runs to {fmt(pat.s_end + max(0.0, -qlo))} mm, into its own first notch at {fmt(s.bend_start)} mm")
        msg = (f"segment {k + 1}'s transmission ({pat.n} notches) " + ("; ".join(bits) if bits else
               f"covers [{fmt(need_lo)}, {fmt(need_hi)}] mm over q ∈ [{fmt(qlo)}, {fmt(qhi)}] mm and ends before its own notches"))
        out.append(result("C704", "pass" if ok else "fail", None, pat.s_end - pat.s_start, need_hi - need_lo, msg,
                          segment=k + 1))
    return out


def _strain(rr: ResolvedRobot, st: CheckSettings) -> list[Check]:
    out = []
    for k in range(1, rr.m):
        s = rr.segments[k]
        spec_limit = (rr.robot.segments[k].transmission.strain_limit
                      if rr.robot.segments[k].transmission is not None else None)
        limit = spec_limit if spec_limit is not None else s.design.strain_design
        for name, tube, eps in zip(("outer", "inner"), (s.design.outer, s.design.inner), transmission_strain(rr, k)):
            hard = tube.material.strain_max
            if eps > hard:
                status = "fail"
            elif eps > limit * (1 + st.strain_rel_tol):
                status = "warn"
            else:
                status = "pass"
            out.append(result("C705", status, None, eps, limit,
                              f"segment {k + 1} {name} transmission: peak strain {pct(eps)} at the largest curvature it "
                              f"follows (limit {pct(limit)}, material {pct(hard)})", segment=k + 1, tube=name))
    return out


def _compression(rr: ResolvedRobot) -> list[Check]:
    """C706 (Euler) and C707 (stress) for each transmission tube under its own segment's tension."""
    buck, stress = [], []
    for k in range(1, rr.m):
        s = rr.segments[k]
        pat = s.pattern
        st = mech.solve_q(s.pairs, list(s.q_range))
        for name, tube, g, tau in (("outer", s.design.outer, pat.g_outer, max(st.tau.max(), 0.0)),
                                      ("inner", s.design.inner, pat.g_inner, max(-st.tau.min(), 0.0))):
            I_min, area = tx.notch_extremes(tube, pat.cut, g, pat.step)  # least over every orientation
            P_cr = math.pi**2 * tube.E * I_min / pat.h**2
            buck.append(result("C706", "pass" if tau <= P_cr else "fail", None, tau, P_cr,
                               f"segment {k + 1} {name} transmission notch (h = {fmt(pat.h)} mm): compression "
                               f"{fmt(tau)} N against Euler's π²EI_min/h² = {fmt(P_cr)} N", segment=k + 1, tube=name))
            sigma = tau / area  # the bending strain is C705's (a stress E·ε beyond the plateau is not linear)
            lim, src = compressive_limit(tube.material)
            stress.append(result("C707", "pass" if sigma <= lim else "fail", None, sigma, lim,
                                 f"segment {k + 1} {name} transmission: axial stress τ/A = {fmt(tau)} N / {fmt(area)} mm² "
                                 f"= {fmt(sigma)} N/mm² against the {src} {fmt(lim)} N/mm²", segment=k + 1, tube=name))
    return buck + stress


def cross_checks(rr: ResolvedRobot, settings: CheckSettings = DEFAULT_SETTINGS) -> list[Check]:
    """The 7xx checks of a robot, in code order. A one-segment robot gets C702 only."""
    if rr.m == 1:
        return _lumen(rr)
    return _nested(rr) + _lumen(rr) + _overlap(rr) + _cover(rr) + _strain(rr, settings) + _compression(rr)


#: the build's workspace sample count: the load checks use the same joint samples as its stiffness section
WORKSPACE_SAMPLES = 8192


def run_robot_checks(rr: ResolvedRobot, settings: CheckSettings = DEFAULT_SETTINGS) -> tuple[list[list[Check]], list[Check]]:
    """Every single-segment check of each segment (proximal first) and the cross-segment checks; with a
    robot file's ``loads``/``requirements`` (2+ segments) also C801–C805 at the build's 16 joint
    samples (:mod:`checks.robot_load_cases`), after the 7xx ones."""
    from cppr_fab.checks import run_checks, sweep

    # each segment's q_range is actuation_range(resolved) (resolve_robot): the sweep reuses it
    per = [run_checks(s.resolved, settings, sweep(s.resolved, settings.q_samples, settings, s.q_range))
           for s in rr.segments]
    cross = cross_checks(rr, settings)
    if rr.m > 1 and ("loads" in rr.robot.extras or "requirements" in rr.robot.extras):
        from cppr_fab.checks import robot_load_cases as rlc
        from cppr_fab.model.workspace import sample_joints

        cross += rlc.run(rr, rlc.samples_of(sample_joints(rr, WORKSPACE_SAMPLES)), settings)
    return per, cross


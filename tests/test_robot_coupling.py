"""Coupling per notch (multisegment.md, coupling; issue 18 item 13): a later segment's tubes add, in
each notch of an earlier segment, the harmonic mean of their local E I over that notch's own span,
given where their cuts fall in it (the inner tube's cuts slide by −q_k; the notch spans move along
the centreline with eq 10's l_j).

Independent references written here: the cut overlap of a span counted notch by notch, the
compliance ∫ ds / E I(s) integrated by ``scipy.integrate.quad`` between the cut edges with the
section moments typed in from their closed form, and one pattern period's mean
(:func:`transmission.tube_response`, tested against its own hand formula in test_robot.py) for
spans of whole periods.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from cppr_fab.app.robot_file import parse_robot
from cppr_fab.model import kinematics as kin
from cppr_fab.model import mechanics as mech
from cppr_fab.model import robot as rb
from cppr_fab.model import transmission as tx
from cppr_fab.model import transmission_polygons as tp
from cppr_fab.model.materials import builtin
from cppr_fab.model.values import Tube, TubeSection

from helpers import template

#: the issue's joints: segment 1 at its push extreme, segment 2 near its push extreme, Δθ = 30°
Q_ISSUE = (-1.8785920509289824, -4.144335534308008)


@pytest.fixture(scope="module")
def two():
    return rb.resolve_robot(parse_robot(template("sec5_two_segment_nitinol")))


def _pattern(n=9, step=math.pi / 2, h=0.8, gap=0.2):
    return tx.Pattern(s_start=3.0, h=h, gap=gap, step=step, n=n, g_outer=1.0, g_inner=1.0, cut="radial")


def _overlaps(pat: tx.Pattern, a: float, b: float, shift: float) -> list[float]:
    """Per orientation and uncut: the span's length in each cut, one notch at a time."""
    K = round(math.pi / pat.step)
    out = [0.0] * K
    for j in range(pat.n):
        lo = pat.s_start + shift + j * (pat.h + pat.gap)
        out[j % K] += max(0.0, min(b, lo + pat.h) - max(a, lo))
    return out + [(b - a) - sum(out)]


@settings(max_examples=200, deadline=None)
@given(st.floats(-5.0, 20.0), st.floats(0.0, 12.0), st.floats(-4.0, 4.0), st.sampled_from([math.pi / 2, math.pi / 3, math.pi]))
def test_span_lengths_count_every_cut_in_the_span(a, length, shift, step):
    pat = _pattern(step=step)
    got = tx.span_lengths(pat, a, a + length, shift)
    # sums of a dozen lengths of order 10 mm: round-off 1e-12 mm
    assert np.allclose(got, _overlaps(pat, a, a + length, shift), rtol=0, atol=1e-12)


@pytest.mark.parametrize("section", [TubeSection("circle", 3.0, 0.1), TubeSection("hexagon", 3.0, 0.15),
                                     TubeSection("square", 3.0, 0.15)])
def test_a_span_of_whole_periods_has_the_period_mean(section):
    """Over whole periods the per-notch mean is one period's (the old model), for every direction."""
    tube = Tube(section, builtin("nitinol_superelastic"))
    cut = "radial" if section.shape == "circle" else "flat"
    g = 0.6 * tx.deepest_cut(tube, cut)
    pat = _pattern(n=12)
    period = 2 * (pat.h + pat.gap)
    ref = tx.tube_response(tube, cut, g, pat.h, pat.gap, pat.step).EI_eff
    T = tx.stiffness_tensors(tube, cut, g, pat.step)
    for start, periods in ((0, 1), (1, 3), (2, 2)):
        a = pat.s_start + start * period
        L = tx.span_lengths(pat, a, a + periods * period)
        got = tx.span_stiffness(L[None, :], tx.directional_stiffness(T, tx.DIRECTIONS))
        assert np.allclose(got, ref, rtol=1e-12, atol=0)


def test_polygon_tensors_are_the_pair_sections_moments():
    tube = Tube(TubeSection("hexagon", 3.0, 0.15), builtin("nitinol_superelastic"))
    g = 0.5 * tp.g_max(tube.section)
    T = tx.stiffness_tensors(tube, "flat", g, math.pi / 2)
    psi = np.linspace(0, 2 * math.pi, 37)
    got = tx.directional_stiffness(T, psi)
    for c, a in enumerate((0.0, math.pi / 2)):
        pair = tp.pair_section(tube.section, g, a)
        assert np.allclose(got[:, c], tube.E * pair.moment(psi - a), rtol=1e-12, atol=0)
    assert np.allclose(got[:, 2], tube.E * tp.uncut_pair(tube.section).moment(psi), rtol=1e-12, atol=0)


def _moments(tube: Tube, g: float) -> tuple[float, float, float]:
    """(I_across, I_along, I_full) of a circular tube with two opposite radial cuts of arc g, mm⁴."""
    r1 = tube.od / 2
    r2 = r1 - tube.wall
    beta = g / (2 * r1)
    K = (r1**4 - r2**4) / 4
    return K * (math.pi - 2 * beta - math.sin(2 * beta)), K * (math.pi - 2 * beta + math.sin(2 * beta)), K * math.pi


def _spans(rr, q1: float, coupled_l=None) -> np.ndarray:
    """(n, 2) segment 1's notches in the later tubes' arc length: eq 10's l_j = h_j / (1 − γ_o κ_j)
    from the uncoupled pair at q₁ (or the given l), notch j from b + Σ_{i<j}(l_i + c)."""
    s1 = rr.segments[0]
    h = np.array([r.h for r in s1.design.notches.rows])
    if coupled_l is None:
        kappa = mech.solve_q(s1.pairs_free, [q1]).kappa[0]
        l = h / (1.0 - s1.pairs_free.gamma_o * kappa)
    else:
        l = coupled_l
    start = s1.design.base_length + np.concatenate([[0.0], np.cumsum(l + s1.design.notches.c)[:-1]])
    return np.stack([start, start + l], axis=1)


def _reference_EI_t(rr, psi: float, q2: float, spans: np.ndarray) -> np.ndarray:
    """(n,) segment 2's two tubes in segment 1's notch spans: l_j / ∫ ds / E I(s) per tube,
    integrated by quad between the cut edges; the inner tube's cuts moved by −q₂."""
    s2 = rr.segments[1]
    pat, d2 = s2.pattern, s2.design
    out = []
    for a, b in spans:
        total = 0.0
        for tube, g, shift in ((d2.outer, pat.g_outer, 0.0), (d2.inner, pat.g_inner, -q2)):
            Ix, Iy, If = _moments(tube, g)
            starts = [pat.s_start + shift + j * (pat.h + pat.gap) for j in range(pat.n)]

            def compliance(s):
                for j, lo in enumerate(starts):
                    if lo <= s < lo + pat.h:
                        rel = psi - j * pat.step
                        return 1.0 / (tube.E * (Ix * math.cos(rel) ** 2 + Iy * math.sin(rel) ** 2))
                return 1.0 / (tube.E * If)

            edges = sorted({e for lo in starts for e in (lo, lo + pat.h) if a < e < b})
            c, _ = quad(compliance, a, b, points=edges, limit=200, epsabs=0, epsrel=1e-13)
            total += (b - a) / c
        out.append(total)
    return np.array(out)


@pytest.mark.parametrize("dtheta_deg", [0.0, 30.0, 75.0])
@pytest.mark.parametrize("q1_at", ["min", "zero", "max"])
@pytest.mark.parametrize("q2_at", ["min", "zero", "max"])
def test_notch_stiffness_is_the_harmonic_mean_over_the_notch_span(two, dtheta_deg, q1_at, q2_at):
    """At segment 1's range ends and 0 (where the model tabulates its notches' drift)."""
    s1, s2 = two.segments
    q1 = {"min": s1.q_range[0], "zero": 0.0, "max": s1.q_range[1]}[q1_at]
    q2 = {"min": s2.q_range[0], "zero": 0.0, "max": s2.q_range[1]}[q2_at]
    th = np.array([[0.3, 0.3 + math.radians(dtheta_deg)]])
    got = rb.pairs_at(s1, 0, th, np.array([[q1, q2]])).EI_t[0]
    ref = _reference_EI_t(two, -math.radians(dtheta_deg), q2, _spans(two, q1))  # ψ = θ₁ − θ₂
    # quad integrates a piecewise-constant function between its jumps exactly up to round-off; the
    # spans agree to the root finder's 1e-11 mm
    assert np.allclose(got, ref, rtol=1e-9, atol=0)


@pytest.mark.parametrize("q1", [-1.3, -0.4, 0.3, 1.7])
def test_notch_drift_between_the_tabulated_q(two, q1):
    s1, s2 = two.segments
    th = np.array([[0.0, 0.5]])
    got = rb.pairs_at(s1, 0, th, np.array([[q1, 1.0]])).EI_t[0]
    ref = _reference_EI_t(two, -0.5, 1.0, _spans(two, q1))
    # l_j(q) is smooth on each side of 0: linear interpolation over 1/16 of a side puts a span end
    # within 1e-6 mm (2e-7 measured), which moves the harmonic mean by at most that over the span
    # times the stiffness ratio of the uncut tube to a cut (≲ 100): 1e-6 / 7 mm × 100 ≈ 1.5e-5
    assert np.allclose(got, ref, rtol=2e-5, atol=0)


def test_the_template_tip_at_the_issues_joints(two):
    """The robot's tip with segment 1 coupled by the quad-integrated stiffness over its notches'
    self-consistent spans (coupled eq 10, iterated) equals the model's; the one-period mean puts
    the tip elsewhere."""
    s1, s2 = two.segments
    th = [0.0, math.radians(30.0)]
    tip = kin.forward(two, kin.joints(0.0, Q_ISSUE, th)).tip_position[0]

    def pose_with(EI_t):
        seg1 = dataclasses.replace(s1, couplings=(), pairs=dataclasses.replace(s1.pairs_free, EI_t=EI_t[None, :]))
        return kin.forward(dataclasses.replace(two, segments=(seg1, s2)), kin.joints(0.0, Q_ISSUE, th))

    spans = _spans(two, Q_ISSUE[0])
    for _ in range(3):
        pose = pose_with(_reference_EI_t(two, -math.radians(30.0), Q_ISSUE[1], spans))
        spans = _spans(two, Q_ISSUE[0], coupled_l=pose.states[0].l[0])
    # the model takes the drift from the uncoupled pair: its l differs by ≤ 0.003 mm summed over
    # the notches (κ by ≤ 2.5 % at a given q): 4e-5 mm at the tip measured, 2e-4 allowed
    assert np.allclose(tip, pose.tip_position[0], rtol=0, atol=2e-4)
    pat, d2 = s2.pattern, s2.design
    period = sum(tx.tube_response(t, pat.cut, g, pat.h, pat.gap, pat.step, psi=np.array([-math.radians(30.0)])).EI_eff[0]
                 for t, g in ((d2.outer, pat.g_outer), (d2.inner, pat.g_inner)))
    # 0.0055 mm: the span means (up to 16 % off the period's) partly cancel along the notches
    assert np.linalg.norm(pose_with(np.full(s1.pairs.n, period)).tip_position[0] - tip) > 3e-3


def test_a_notch_beyond_the_pattern_gets_the_uncut_tubes(two):
    s1, s2 = two.segments
    short = dataclasses.replace(s2.pattern, n=s2.pattern.n // 2)  # ends inside segment 1's bend
    cp = rb._couplings(s1.design, s1.pairs_free, s1.q_range, [(1, s2.design, short)])[0]
    e = cp.EI(np.array([0.0, 1.0]))
    beyond = s1.bend_start + np.cumsum(s1.pairs.h + s1.design.notches.c) - s1.design.notches.c - s1.pairs.h > short.s_end
    assert beyond.any() and not beyond.all()
    assert np.allclose(e[:, beyond], cp.EI_full, rtol=1e-12, atol=0)
    assert np.all(e[:, ~beyond] < cp.EI_full)

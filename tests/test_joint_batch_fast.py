"""The batch path of ``simulate --joints`` (issue 19 item 6: 10⁶ sets within 15 s) against the
straightforward per-set evaluation written here, on random sets and on sets at the pattern's
breakpoints and the joints' limits.

The fast path: each notch's transmission compliance in one pass (:func:`transmission.span_compliance`),
Newton on (κ_o, τ) at once (:func:`mechanics.solve_q`), running sums for the planar shape and
written-out frame products. The references here: the cuts counted notch by notch, the tension by
Brent's method on eq 8 with eq 7 solved per notch (:func:`mechanics.kappa_o_from_tension`, unchanged
by the batch work), eq 11's bends walked notch by notch and the frames multiplied as 4×4 matrices
(multisegment.md, frames).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cppr_fab.app import joint_batch
from cppr_fab.app.joints_file import JointSets, columns
from cppr_fab.app.robot_file import parse_robot
from cppr_fab.model import kinematics as kin
from cppr_fab.model import mechanics as mech
from cppr_fab.model import robot as rb
from cppr_fab.model import transmission as tx
from cppr_fab.model.roots import exact_root

from helpers import template


@pytest.fixture(scope="module")
def two():
    return rb.resolve_robot(parse_robot(template("sec5_two_segment_nitinol")))


# --------------------------------------------------------------------------- span compliance


def _compliance_by_notch(pat: tx.Pattern, EI: np.ndarray, a: float, b: float, shift: float) -> float:
    """∫ ds / E I over [a, b]: each notch's overlap with the span at its orientation's E I, the rest uncut."""
    K = round(math.pi / pat.step)
    total, cut = 0.0, 0.0
    for j in range(pat.n):
        lo = pat.s_start + shift + j * (pat.h + pat.gap)
        ell = max(0.0, min(b, lo + pat.h) - max(a, lo))
        total += ell / EI[j % K]
        cut += ell
    return total + (b - a - cut) / EI[K]


@settings(max_examples=150, deadline=None)
@given(st.floats(-5.0, 20.0), st.floats(0.0, 12.0), st.floats(-4.0, 4.0),
       st.sampled_from([math.pi / 2, math.pi / 3, math.pi]), st.integers(0, 2**32 - 1))
def test_span_compliance_counts_every_cut_at_its_stiffness(a, length, shift, step, seed):
    pat = tx.Pattern(s_start=3.0, h=0.8, gap=0.2, step=step, n=9, g_outer=1.0, g_inner=1.0, cut="radial")
    K = round(math.pi / step)
    EI = np.random.default_rng(seed).uniform(1e3, 5e4, K + 1)
    got = tx.span_compliance(pat, EI[:, None], np.array([[a]]), np.array([[a + length]]), np.array([shift]))[0, 0]
    # a sum of a dozen terms ℓ/EI: round-off 1e-13 relative, and the ends' positions (~10 mm) to an
    # ulp each (2e-15 mm over EI ≥ 1e3)
    assert got == pytest.approx(_compliance_by_notch(pat, EI, a, a + length, shift), rel=1e-12, abs=1e-17)


def test_span_compliance_at_the_pattern_breakpoints():
    """Span ends on every notch edge, just either side of it, and before and past the pattern."""
    pat = tx.Pattern(s_start=3.0, h=0.8, gap=0.2, step=math.pi / 2, n=9, g_outer=1.0, g_inner=1.0, cut="radial")
    edges = np.concatenate([pat.z_bases(), pat.z_bases() + pat.h, [pat.s_start - 2.0, pat.s_end + 2.0]])
    ends = np.concatenate([edges, np.nextafter(edges, -np.inf), np.nextafter(edges, np.inf)])
    a, b = np.meshgrid(ends, ends)
    a, b = np.minimum(a, b).ravel(), np.maximum(a, b).ravel()
    EI = np.array([2e3, 7e3, 3e4])
    got = tx.span_compliance(pat, np.repeat(EI[:, None], a.size, axis=1), a[None], b[None], np.zeros(a.size))[0]
    want = np.array([_compliance_by_notch(pat, EI, x, y, 0.0) for x, y in zip(a, b)])
    assert np.allclose(got, want, rtol=1e-12, atol=1e-17)  # as above


# --------------------------------------------------------------------------- the tension solve


def _tension_by_brent(p: mech.NotchPairs, q: float) -> float:
    """τ with Σ d_j h_j κ_oj(τ) = q (eq 8), κ_oj(τ) from eq 7 per notch, notch 1 blocked for τ < 0."""
    if q == 0.0:
        return 0.0

    def excess(tau):
        ko = mech.kappa_o_from_tension(p, np.array([tau]))[0]
        if tau < 0:
            ko[0] = 0.0
        return float(np.sum(p.d * p.h * ko)) - q

    far = math.copysign(1.0, q)
    while excess(far) * far < 0:  # q(τ) increases: grow the bracket on q's side
        far *= 2.0
    return exact_root(excess, min(0.0, far), max(0.0, far))


@pytest.mark.parametrize("coupled", [False, True])
def test_tension_solve_matches_brent_per_q(two, coupled):
    s1 = two.segments[0]
    p = s1.pairs if coupled else s1.pairs_free
    top = float(np.sum(p.h))
    q = np.array([s1.q_range[0], -1e-9, 0.0, 1e-9, 0.3, s1.q_range[1], 0.9 * top, 0.999 * top, -3.0 * top])
    st_ = mech.solve_q(p, q)
    want = np.array([_tension_by_brent(p, float(v)) for v in q])
    # both are roots to round-off; the tension's relative error is that of q(τ) (≈ 1e-16) times
    # q / (τ dq/dτ) (≤ 30 even near the pull limit)
    assert np.allclose(st_.tau, want, rtol=1e-12, atol=0)
    assert np.allclose(st_.q, q, rtol=1e-12, atol=1e-18)  # eq 8 holds at the solution


# --------------------------------------------------------------------------- whole sets


def _reference_EI_t(seg: rb.ResolvedSegment, i: int, theta: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(n,) the later segments' stiffness in segment i's notches for one set: span_lengths per tube
    (tested notch by notch in test_robot_coupling.py) and their series harmonic mean."""
    total = np.zeros(seg.pairs.n)
    for c in seg.couplings:
        spans = c.spans_at(np.array([q[i]]))[0]
        psi = theta[i] - theta[c.k]
        for tensor, shift in zip(c.tensors, (0.0, -q[c.k])):
            lengths = tx.span_lengths(c.pattern, spans[:, 0], spans[:, 1], shift)
            total += tx.span_stiffness(lengths, tx.directional_stiffness(tensor, psi))
    return total


def _planar_tip(p: mech.NotchPairs, kappa: np.ndarray, l: np.ndarray, tip_length: float) -> np.ndarray:
    """4×4 tip frame in the pair's own frame: eq 11 bend by bend, then each rigid section (x–z plane)."""
    x = z = th = 0.0
    for j in range(p.n):
        a = kappa[j] * l[j]
        if abs(a) > 1e-6:
            u, w = l[j] * (1 - math.cos(a)) / a, l[j] * math.sin(a) / a
        else:  # the series (1 − cos a) / a and sin a / a to a³ and a²
            u, w = l[j] * (a / 2 - a**3 / 24), l[j] * (1 - a * a / 6)
        x, z = x + math.cos(th) * u + math.sin(th) * w, z - math.sin(th) * u + math.cos(th) * w
        th += a
        reach = p.c + (tip_length if j == p.n - 1 else 0.0)
        x, z = x + reach * math.sin(th), z + reach * math.cos(th)
    T = np.eye(4)
    T[0, 0], T[0, 2], T[2, 0], T[2, 2] = math.cos(th), math.sin(th), -math.sin(th), math.cos(th)
    T[0, 3], T[2, 3] = x, z
    return T


def _reference_set(rr: rb.ResolvedRobot, z0: float, q: np.ndarray, theta: np.ndarray):
    """(tip (3,), direction (3,), τ (K,), peak strain (K,)) of one set, straightforwardly."""
    F = kin.trans_z(z0) @ kin.rot_z(theta[0])
    taus, peaks, prev, arc = [], [], theta[0], 0.0
    for i, seg in enumerate(rr.segments):
        d = seg.design
        p = seg.pairs_free if not seg.couplings else \
            dataclasses.replace(seg.pairs_free, EI_t=_reference_EI_t(seg, i, theta, q))
        F = F @ kin.trans_z(d.base_length) if i == 0 else F @ kin.rot_z(theta[i] - prev) @ kin.trans_z(d.base_length - arc)
        prev = theta[i]
        tau = _tension_by_brent(p, float(q[i]))
        ko = mech.kappa_o_from_tension(p, np.array([tau]))[0]
        if tau < 0:
            ko[0] = 0.0
        kappa = ko / (1 + p.gamma_o * ko)
        l = p.h / (1 - p.gamma_o * kappa)
        ki = ko / (1 - p.d * ko)
        F = F @ _planar_tip(p, kappa, l, d.tip_length)
        arc = d.base_length + l.sum() + p.n * p.c + d.tip_length
        taus.append(tau)
        peaks.append(max(np.max(np.abs(ko) * np.maximum(p.e_back_o, p.e_cut_o)),
                         np.max(np.abs(ki) * np.maximum(p.e_back_i, p.e_cut_i))))
    return F[:3, 3], F[:3, 2], np.array(taus), np.array(peaks)


def _breakpoint_q2(rr: rb.ResolvedRobot, q1: float) -> list[float]:
    """Segment 2 pulls that put a notch edge of its inner tube's pattern exactly on an end of one of
    segment 1's notch spans (the cut then slides -q2)."""
    s1, s2 = rr.segments
    c, pat = s1.couplings[0], s2.pattern
    spans = c.spans_at(np.array([q1]))[0]
    edges = np.concatenate([pat.z_bases(), pat.z_bases() + pat.h])
    lo, hi = s2.q_range
    out = [float(e - x) for x in spans.ravel()[::3] for e in edges]  # q2 = edge − span end ⇒ the edge moves onto it
    return [v for v in out if lo <= v <= hi][:12]


def test_batch_equals_the_per_set_evaluation(two, monkeypatch):
    rr = two
    s1, s2 = rr.segments
    rng = np.random.default_rng(19)
    z_lo, z_hi = rr.robot.z0_range
    rows = [[rng.uniform(z_lo, z_hi), rng.uniform(*s1.q_range), rng.uniform(-180, 180), rng.uniform(*s2.q_range),
             rng.uniform(-180, 180)] for _ in range(40)]
    limits = [(z, q1, t1, q2, t2) for z in (z_lo, z_hi) for q1 in (*s1.q_range, 0.0) for q2 in (*s2.q_range, 0.0)
              for t1, t2 in ((-180.0, 180.0), (0.0, 90.0))]
    beyond = [(z_hi + 1.0, s1.q_range[1] + 0.05, 30.0, s2.q_range[0] - 0.2, -30.0)]  # flagged OUTSIDE, evaluated
    breaks = [(5.0, q1, 10.0, q2, 100.0) for q1 in (0.0, s1.q_range[0], 0.5 * s1.q_range[1])
              for q2 in _breakpoint_q2(rr, q1)]
    values = np.array(rows + limits + beyond + breaks, float)
    sets = JointSets("sets.npy", values, lambda i, c: f"row {i}")
    monkeypatch.setattr(joint_batch, "BLOCK", 16)  # several blocks, the last one short
    got = joint_batch.evaluate(rr, sets)
    z0, q, th = sets.arrays()
    want = [_reference_set(rr, z0[i], q[i], th[i]) for i in range(sets.m)]
    for name, col in (("tip", 0), ("direction", 1), ("tau", 2), ("peak", 3)):
        ref = np.array([w[col] for w in want])
        # round-off only: 1e-12 of each column's largest magnitude (a tip coordinate or a tension
        # passing through 0 has no relative accuracy of its own)
        tol = 1e-12 * np.abs(ref).max(axis=0)
        assert np.all(np.abs(getattr(got, name) - ref) <= tol), name
    assert columns(2) == ["z0_mm", "q1_mm", "theta1_deg", "q2_mm", "theta2_deg"]
    assert got.within.tolist() == [True] * (len(rows) + len(limits)) + [False] + [True] * len(breaks)
    assert len(breaks) >= 12

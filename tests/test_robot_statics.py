"""The robot's tip compliance (model/robot_statics.py) against the single segment and a closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cppr_fab.app.design_file import load_design
from cppr_fab.app.robot_file import load_robot
from cppr_fab.model import compliance as cp
from cppr_fab.model import loads as ld
from cppr_fab.model import robot_statics as rs
from cppr_fab.model import statics as stx
from cppr_fab.model import torsion
from cppr_fab.model.design import resolve
from cppr_fab.model.robot import resolve_robot, robot_from_resolved
from cppr_fab.model.sections import notch_section
from tests.helpers import ROOT


@pytest.fixture(scope="module")
def sec5():
    return resolve_robot(load_robot(ROOT / "templates" / "sec5_two_segment_nitinol.json"))


@pytest.mark.parametrize("q", [0.0, 1.5, -1.5])
def test_one_segment_robot_is_the_segment(q):
    r = resolve(load_design(ROOT / "templates" / "table1_nitinol.json"))
    C1 = rs.robot_compliance(robot_from_resolved(r), 0.0, [q], [0.0])
    C = cp.compliance(stx.solve(stx.chain(r.design, q), ld.LoadCase()), r.design).C
    assert np.max(np.abs(C1 - C)) <= 1e-12 * np.max(np.abs(C))
    # turning the base by θ turns the compliance: C(θ) = R C(0) Rᵀ per 3 × 3 block
    a = 0.7
    Ca = rs.robot_compliance(robot_from_resolved(r), 0.0, [q], [a])
    R = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    RR = np.kron(np.eye(2), R)
    assert np.max(np.abs(Ca - RR @ C @ RR.T)) <= 1e-12 * np.max(np.abs(C))


def _EI_sym(d):
    rows = d.notches.rows
    return sum(t.E * notch_section(t.section, d.cut, np.array(g)).I_sym
               for t, g in ((d.outer, [r.g_outer for r in rows]), (d.inner, [r.g_inner for r in rows])))


def test_two_segment_out_of_plane_through_the_transmission(sec5):
    """Straight robot, out-of-plane tip force: F Σ_j [(L − s_j)³ − (L − s_j − h_j)³] / (3 EI'_j) over
    both segments' notches (docs/loads.md), EI'_j of segment 1 including segment 2's transmission
    tubes bending across its plane (each notch's own EI at ψ = 90°, the coupling's per-notch mean)."""
    s1, s2 = sec5.segments
    d1, d2 = s1.design, s2.design
    pat = s2.pattern
    # the transmission's stiffness in each of segment 1's notches across its plane (ψ = 90°): the
    # per-notch harmonic mean over the notch's own span (model.robot.Coupling, held to a quadrature
    # of 1/EI over the cut positions in test_robot_coupling)
    EI_t90 = sum(c.EI(np.pi / 2) for c in s1.couplings)[0]
    z1 = np.array(d1.notches.z_bases(d1.base_length))
    h1 = np.array([r.h for r in d1.notches.rows])
    covered = (z1 >= pat.s_start) & (z1 + h1 <= pat.s_end)
    assert covered.all()
    z2 = np.array(d2.notches.z_bases(d2.base_length))
    h2 = np.array([r.h for r in d2.notches.rows])
    L = d2.outer_length  # the straight robot's tip, from the base

    def closed(with_transmission):
        EI1 = _EI_sym(d1) + (EI_t90 if with_transmission else 0.0)
        f = lambda s, h, EI: np.sum(((L - s) ** 3 - (L - s - h) ** 3) / (3 * EI))  # noqa: E731
        return f(z1, h1, EI1) + f(z2, h2, _EI_sym(d2))

    C = rs.robot_compliance(sec5, 0.0, [0.0, 0.0], [0.0, 0.0], k=64)
    # k = 64: the midpoint rule leaves Σ h³/(12·64²) per notch, below 1e-4 of the integral
    assert C[1, 1] == pytest.approx(closed(True), rel=1e-4)
    # a tip moment Mx bends every notch by the same moment: C[3, 3] = Σ_j h_j / EI'_j
    f = lambda h, EI: np.sum(h / EI)  # noqa: E731
    assert C[3, 3] == pytest.approx(f(h1, _EI_sym(d1) + EI_t90) + f(h2, _EI_sym(d2)), rel=1e-12)


def _in_plane_rotation_per_moment(d, EI_t):
    """A straight pair (q = 0) under a tip moment M in its plane, linear: every notch carries
    M + Δτ d_j (eq 7 with the transmission's EI_t, κ_o ≈ κ); the actuator holds q:
    Σ d_j h_j κ_j + Δτ C_ax = 0, C_ax the tubes' axial compliance ∫ ds/(E A) (inner to the actuator).
    Returns the tip rotation per unit M, Σ h_j κ_j / M."""
    from cppr_fab.model.sections import uncut_section

    rows = d.notches.rows
    so = notch_section(d.outer.section, d.cut, np.array([r.g_outer for r in rows]))
    si = notch_section(d.inner.section, d.cut, np.array([r.g_inner for r in rows]))
    sign = np.array([1.0 if np.cos(r.phi_outer) < 0 else -1.0 for r in rows])
    dd = sign * si.gamma + sign * so.gamma  # γ_i − γ_o with γ_o = −sign γ̄_o, γ_i = sign γ̄_i
    h = np.array([r.h for r in rows])
    EI = d.outer.E * so.I + d.inner.E * si.I + EI_t
    Ao, Ai = float(uncut_section(d.outer.section).area), float(uncut_section(d.inner.section).area)
    rigid = d.outer_length - h.sum()
    C_ax = (np.sum(h / (d.outer.E * so.area)) + rigid / (d.outer.E * Ao)
            + np.sum(h / (d.inner.E * si.area)) + (rigid + d.inner_extension) / (d.inner.E * Ai))
    a, b, c = np.sum(h / EI), np.sum(dd * h / EI), np.sum(dd * dd * h / EI)
    return a - b * b / (c + C_ax)


def test_two_segment_in_plane_through_the_transmission(sec5):
    """Straight robot, tip moment My in both pairs' plane: the rotations of the two pairs add, pair 1's
    with segment 2's transmission stiffness (each notch's own, at ψ = 0, in the bending plane) in every notch
    it covers — the coupling the robot model keeps; leaving it out changes the answer 100× beyond
    the tolerance."""
    s1, s2 = sec5.segments
    d1, d2 = s1.design, s2.design
    # per notch, in the bending plane (ψ = 0; see the out-of-plane test)
    EI_t0 = sum(c.EI(0.0) for c in s1.couplings)[0]
    C = rs.robot_compliance(sec5, 0.0, [0.0, 0.0], [0.0, 0.0], k=1)
    expect = _in_plane_rotation_per_moment(d1, EI_t0) + _in_plane_rotation_per_moment(d2, 0.0)
    without = _in_plane_rotation_per_moment(d1, 0.0) + _in_plane_rotation_per_moment(d2, 0.0)
    # linear, uniform moment: one element per notch is exact; 1e-9 leaves room for the κ_i = κ_o/(1 − dκ_o)
    # and eq 9 curvature terms the closed form linearises (zero at q = 0) and round-off
    assert C[4, 4] == pytest.approx(expect, rel=1e-9)
    assert abs(without / expect - 1) > 100 * 1e-9


def test_two_segment_torque_twists_the_transmission(sec5):
    """A tip torque about the straight robot's axis twists pair 2's notches and every cell of its
    transmission (Saint-Venant, torsion.py); pair 1's own notches carry none (the tubes turn freely
    in each other's bore)."""
    s1, s2 = sec5.segments
    pat = s2.pattern
    d1, d2 = s1.design, s2.design
    h2 = np.array([r.h for r in d2.notches.rows])
    own = np.sum(h2 / torsion.pair_GJ(d2))
    # every cell of the pattern twists: its whole length, wherever it lies along the robot
    assert 0 < pat.s_start and pat.s_end < d2.base_length
    expect = own + (pat.s_end - pat.s_start) / rs.pattern_GJ(d2, pat)
    C = rs.robot_compliance(sec5, 0.0, [0.0, 0.0], [0.0, 0.0])
    assert C[5, 5] == pytest.approx(expect, rel=1e-12)


def test_two_segment_symmetric_when_bent(sec5):
    C = rs.robot_compliance(sec5, 0.0, [1.0, 1.0], [0.0, 1.0])
    # Maxwell–Betti to 1e-6 relative (the midpoint rule's asymmetry on bent elements, ~1e-8 here)
    assert np.max(np.abs(C - C.T)) <= 1e-6 * np.max(np.abs(C))
    assert np.all(np.linalg.eigvalsh(0.5 * (C + C.T)) > 0)


def test_transmission_ring_bending_against_a_hand_solution(sec5):
    """The rings' in-plane bending (model/transmission_torsion.py) for bridges 90° apart, against a
    hand solution that uses the loading's antisymmetry about each bridge instead of the model's
    mean-subtracted redundant: the moment per F R on [0, π/4] from a bridge is
    m(φ) = (√2 − 1)/2 − (1 − cos(π/4 − φ))/√2 (zero at the bridge, the statics of the eighth ring), and
    Castigliano gives the twist per torque 2 R ∫₀^{π/4} m² dφ / (E w t³/12). With vanishing bridges
    the bridge-torsion redundant drops out; to 1e-9 (48-point Gauss against quad). This replaces the
    old check against issue 20's fixed-guided estimate (7.6 + 1.6 N·mm/rad), which the FEA showed
    to be 3.5–16× too stiff (tests/test_fea_torsion.py holds the new form against the FEA)."""
    from scipy.integrate import quad

    from cppr_fab.model import transmission_torsion as tt

    s2 = sec5.segments[1]
    pat, d = s2.pattern, s2.design
    for t in (d.outer, d.inner):
        R = (t.od - t.wall) / 2
        m = lambda f: (math.sqrt(2) - 1) / 2 - (1 - math.cos(math.pi / 4 - f)) / math.sqrt(2)
        hand = 2 * R * quad(lambda f: m(f) ** 2, 0, math.pi / 4)[0] / (t.E * pat.gap * t.wall**3 / 12)
        assert tt.ring_compliance(t, 1e-12, pat.h, pat.gap, math.pi / 2) == pytest.approx(hand, rel=1e-9)
        # the bridges' torsion only stiffens the ring
        assert tt.ring_compliance(t, 0.2, pat.h, pat.gap, math.pi / 2) < hand
        # aligned bridges (step 0 or 180°) pass the forces straight on
        assert tt.ring_compliance(t, 0.2, pat.h, pat.gap, math.pi) == 0.0
    # the uncut tubes' G J / L to the three digits issue 20 quotes (474, 180 N·mm/rad)
    L = pat.s_end - pat.s_start
    for t, uncut in ((d.outer, 474), (d.inner, 180)):
        assert torsion.shear_modulus(t.E) * torsion.closed_J(t.section) / L == pytest.approx(uncut, abs=1.0)
    # both tubes in parallel, each a period's cell and ring in series averaged over h + gap
    per = [tt.period_compliance(t, rs._bridge_width(t, pat.cut, g), rs.cell_J(t, pat.cut, g), pat.h, pat.gap, pat.step)
           for t, g in ((d.outer, pat.g_outer), (d.inner, pat.g_inner))]
    assert rs.pattern_GJ(d, pat) == pytest.approx(sum((pat.h + pat.gap) / c for c in per), rel=1e-12)


@pytest.mark.parametrize("step_deg", [30.0, 60.0, 90.0, 120.0])
def test_transmission_ring_bending_against_the_whole_ring(sec5, step_deg):
    """The ring's in-plane bending for any step, against the whole ring solved without its symmetry:
    cut once, its three redundants (moment and force at the cut) by least squares of ∫ M² dφ
    (Menabrea), the four tangential bridge forces (+F at 0 and π, −F at α and π + α) carried round by
    statics; c = R ∫ m² dφ / (4 E I) per T = 2 F R. The model cuts on mirror lines and keeps one
    redundant; to 1e-6 (the midpoint rule on 4 × 50 000 points against 48-point Gauss; vanishing bridges)."""
    from cppr_fab.model import transmission_torsion as tt

    t = sec5.segments[1].design.inner
    gap, h = 0.2, 0.8
    a = math.radians(step_deg)
    loads = sorted([(0.0, 1.0), (math.pi, 1.0), (a % math.pi, -1.0), (a % math.pi + math.pi, -1.0)])
    cut = 0.5 * (loads[0][0] + loads[1][0])
    knots = [cut] + [p for p, _ in loads if p > cut] + [p + 2 * math.pi for p, _ in loads if p <= cut] + [cut + 2 * math.pi]
    # the midpoint rule on each smooth stretch between load points (M jumps in slope there)
    edges = [np.linspace(lo, hi, 50_001) for lo, hi in zip(knots[:-1], knots[1:])]
    phi = np.concatenate([0.5 * (e[1:] + e[:-1]) for e in edges])
    w = np.concatenate([np.diff(e) for e in edges])
    P = np.stack([np.cos(phi), np.sin(phi)], -1)

    def moment_of(point, force):  # z-moment about P(φ) of a force at point (unit radius)
        return (point[0] - P[:, 0]) * force[1] - (point[1] - P[:, 1]) * force[0]

    pc = np.array([math.cos(cut), math.sin(cut)])
    basis = np.stack([np.ones_like(phi), moment_of(pc, (1.0, 0.0)), moment_of(pc, (0.0, 1.0))], -1)
    m0 = np.zeros_like(phi)
    for p, sgn in loads:
        pk = p if p > cut else p + 2 * math.pi
        e_t = (-math.sin(p) * sgn, math.cos(p) * sgn)
        m0 += np.where(phi > pk, moment_of((math.cos(p), math.sin(p)), e_t), 0.0)
    sw = np.sqrt(w)
    x = np.linalg.lstsq(basis * sw[:, None], -m0 * sw, rcond=None)[0]
    m = m0 + basis @ x
    R = (t.od - t.wall) / 2
    whole = R * np.sum(w * m * m) / (4 * t.E * gap * t.wall**3 / 12)
    assert tt.ring_compliance(t, 1e-12, h, gap, a) == pytest.approx(whole, rel=1e-6)

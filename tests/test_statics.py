"""The segment under load (model/statics.py, compliance.py), against computations it does not share.

* zero load against today's kinematics (mechanics.solve_q / shape), every template;
* an uncut pair under a tip force against PL³/(3EI) and against the elastica solved here with
  scipy.integrate.solve_bvp;
* a notched pair under a tip force against a Kirchhoff rod of the same piecewise stiffness, written
  here from the rod equations and solved by shooting (solve_ivp + scipy.optimize.root);
* the compliance: Maxwell–Betti symmetry and central differences of the loaded solve;
* gravity: the weight in the base reaction, flipped gravity flips the deflection, no density refused.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_bvp, solve_ivp
from scipy.optimize import brentq, root

from cppr_fab.app.design_file import load_design
from cppr_fab.model import compliance as cp
from cppr_fab.model import loads as ld
from cppr_fab.model import mechanics as mech
from cppr_fab.model import statics as stx
from cppr_fab.model.design import resolve
from cppr_fab.model.robot import pairs_at, resolve_robot
from cppr_fab.model.sections import notch_section, uncut_section
from cppr_fab.model.values import NotchRow, NotchTable
from tests.helpers import ROBOT_TEMPLATES, ROOT, TEMPLATES


@pytest.fixture(scope="module")
def table1():
    return resolve(load_design(ROOT / "templates" / "table1_nitinol.json")).design


def tip_case(fx=0.0, fz=0.0, my=0.0, fy=0.0):
    return ld.LoadCase(points=(ld.PointLoad(force=(fx, fy, fz), moment=(0.0, my, 0.0)),))


def _today(p, d, q):
    """Notch bases and tip of today's model in the base frame: (n + 1, 3) x, z, θ."""
    sh = mech.shape(p, mech.solve_q(p, [q]), d.tip_length)
    return np.stack([sh.x[0], sh.z[0] + d.base_length, sh.theta[0]], axis=-1)


def _check_zero_load(d, p, q_range):
    for q in (q_range[0], 0.5 * q_range[0], 0.0, 0.5 * q_range[1], q_range[1]):
        if p.n == 1 and q < 0:
            continue
        ref = _today(p, d, q)
        for k in (1, 3):
            ch = stx.chain(d, q, k=k, pairs=p)
            st = stx.solve(ch, ld.LoadCase())
            # every notch base: piece 1 + j(k + 1) starts notch j; the tip is the last point
            got = np.vstack([st.points[1 + np.arange(p.n) * (k + 1)], st.points[-1]])
            scale = max(1.0, float(np.max(np.abs(ref[:, :2]))))
            # 1e-12 relative: the same formulas evaluated in another order (cumsums against a loop)
            assert np.max(np.abs(got - ref)) <= 1e-12 * scale, (d.name, q, k)
            # and the unloaded state balances every element exactly (eq 7 at each midpoint)
            r = stx.residual(ch, stx.unloaded_x(ch)[None], stx.place(ch, stx.layout(ch, ld.LoadCase())))
            assert np.max(np.abs(r)) <= 1e-12, (d.name, q, k)


@pytest.mark.parametrize("path", TEMPLATES, ids=lambda p: p.stem)
def test_zero_load_is_todays_model(path):
    from cppr_fab.model.robot import actuation_range

    r = resolve(load_design(path))
    _check_zero_load(r.design, mech.notch_pairs(r.design), actuation_range(r))


@pytest.mark.parametrize("path", ROBOT_TEMPLATES, ids=lambda p: p.stem)
def test_zero_load_is_todays_model_robot_segments(path):
    from cppr_fab.app.robot_file import load_robot

    rr = resolve_robot(load_robot(path))
    theta = np.zeros((1, rr.m))
    for i, seg in enumerate(rr.segments):
        p = pairs_at(seg, i, theta)
        if p.EI_t is not None:
            p = dataclasses.replace(p, EI_t=np.asarray(p.EI_t)[0])
        _check_zero_load(seg.design, p, seg.q_range)


# --------------------------------------------------------------------------- uncut pair


def _uncut(d, L):
    """The design's two tubes uncut over length L: one 'notch' of depth 0, no rigid parts."""
    row = NotchRow(h=L, g_outer=0.0, g_inner=0.0, phi_outer=math.pi)
    return dataclasses.replace(d, notches=NotchTable(c=0.0, rows=(row,)), base_length=0.0, tip_length=0.0)


def _EI_uncut(d):
    return sum(t.E * float(uncut_section(t.section).I) for t in (d.outer, d.inner))


def test_uncut_pair_small_load_is_the_cantilever(table1):
    L = 100.0
    d = _uncut(table1, L)
    EI = _EI_uncut(d)
    F = 1e-4 * 3 * EI / L**2  # tip deflection 1e-4 L: the geometric nonlinearity is ~1e-9 relative
    k = 1000  # constant-curvature elements: the midpoint rule errs by 1/(4k²) = 2.5e-7 relative
    st = stx.solve(stx.chain(d, 0.0, k=k), tip_case(fx=F))
    expect = F * L**3 / (3 * EI)
    assert abs(st.tip[0] / expect - 1) < 1e-6
    assert abs(st.tip[2] / (F * L**2 / (2 * EI)) - 1) < 1e-6  # tip rotation PL²/(2EI)


def _elastica(F_over_EI, L):
    """Inextensible elastica, a transverse dead tip force along +x: θ'' = −(F/EI) cos θ,
    θ(0) = 0, θ'(L) = 0, x' = sin θ, z' = cos θ from the clamped base."""
    s = np.linspace(0, L, 401)

    def f(s, y):
        return np.vstack([y[1], -F_over_EI * np.cos(y[0]), np.sin(y[0]), np.cos(y[0])])

    def bc(a, b):
        return np.array([a[0], b[1], a[2], a[3]])

    y0 = np.vstack([F_over_EI * (L * s - s**2 / 2), F_over_EI * (L - s), F_over_EI * (L * s**2 / 2 - s**3 / 6), s])
    sol = solve_bvp(f, bc, s, y0, tol=1e-10, max_nodes=100000)
    assert sol.success
    return sol.y[:, -1]


@pytest.mark.parametrize("angle_deg", [30.0, 60.0])
def test_uncut_pair_large_deflection_is_the_elastica(table1, angle_deg):
    L = 100.0
    d = _uncut(table1, L)
    EI = _EI_uncut(d)
    f = brentq(lambda a: _elastica(a, L)[0] - math.radians(angle_deg), 1e-6 / L**2, 5.0 / L**2, xtol=1e-16)
    theta, _, x, z = _elastica(f, L)
    st = stx.solve(stx.chain(d, 0.0, k=32), tip_case(fx=f * EI))
    defl = math.hypot(x, L - z)
    # 0.5 % of the deflection (the bound) at k = 32; the axial stretch the elastica leaves out
    # (F/EA ≈ 1e-4) and the midpoint rule (≈ 1/(4k²) = 2.4e-4) are both below it
    assert math.hypot(st.tip[0] - x, st.tip[1] - z) < 5e-3 * defl
    assert abs(st.tip[2] - theta) < 5e-3 * theta


# --------------------------------------------------------------------------- notched pair: Kirchhoff rod


def _rod(d, q, F, My=0.0):
    """Tip (x, z, θ) of the pair as a Kirchhoff rod (docs/loads.md), by shooting on the tip position
    and the tension change. Written from the rod equations: material arc s along each tube's notch,
    θ' = κ_o, r' = (1 + γ_o κ_o + Δε_o)(sin θ, cos θ) in a notch (eq 10 per unit length), rigid parts
    straight; κ_o from eq 7 with the moment of the tip load about the current point, the axial load
    N = F·t carried by the outer tube (eccentric by γ_o); the actuator holds q: ∫ d (κ_o − κ_o⁰) ds
    + Δτ C_i − ∫ Δε_o ds = 0 with Δε_o = (N − Δτ)/(E_o A_o)."""
    rows = d.notches.rows
    o, i = d.outer, d.inner
    so = notch_section(o.section, d.cut, np.array([r.g_outer for r in rows]))
    si = notch_section(i.section, d.cut, np.array([r.g_inner for r in rows]))
    sign = np.array([1.0 if math.cos(r.phi_outer) < 0 else -1.0 for r in rows])
    g_o, g_i = -sign * so.gamma, sign * si.gamma
    dd = g_i - g_o
    a, b = o.E * so.I, i.E * si.I
    h = np.array([r.h for r in rows])
    c = d.notches.c
    Ao, Ai = float(uncut_section(o.section).area), float(uncut_section(i.section).area)

    def kappa_o(M, j):  # eq 7: a k + b k/(1 − d k) = M, the root through 0
        B = a[j] + b[j] + M * dd[j]
        return 2 * M / (B + math.sqrt(B * B - 4 * a[j] * dd[j] * M))

    # unloaded tension: eq 7 and eq 8 by bisection on τ
    def q_of(tau):
        return sum(dd[j] * h[j] * kappa_o(tau * dd[j], j) for j in range(len(rows)))

    def q_of_push(tau):  # pushing: notch 1 held straight
        return q_of(tau) - dd[0] * h[0] * kappa_o(tau * dd[0], 0)

    tau0 = 0.0
    if q > 0:
        tau0 = brentq(lambda t: q_of(t) - q, 0.0, 1e3, xtol=1e-15)
    elif q < 0:
        tau0 = brentq(lambda t: q_of_push(t) - q, -1e3, 0.0, xtol=1e-15)
    rigid = [c] * (len(rows) - 1) + [c + d.tip_length]
    C_i = (sum(h / (i.E * si.area)) + (sum(rigid) + d.base_length + d.inner_extension) / (i.E * Ai))
    Fx, Fz = F

    def run(u):
        X, Z, dtau = u
        N0 = Fz  # the base is straight
        eps = (N0 - dtau) / (o.E * Ao)
        x, z, th, I = 0.0, d.base_length * (1 + eps), 0.0, -d.base_length * eps
        for j in range(len(rows)):
            def f(s, y, j=j):
                th, x, z, _ = y
                N = Fx * math.sin(th) + Fz * math.cos(th)
                m = (Z - z) * Fx - (X - x) * Fz + My
                blocked = j == 0 and tau0 < 0  # the first-notch rule of Sec. II-E (model.md)
                ko = 0.0 if blocked else kappa_o((tau0 + dtau) * dd[j] + N * g_o[j] + m, j)
                e = (N - dtau) / (o.E * so.area[j])
                ko0 = 0.0 if blocked else kappa_o(tau0 * dd[j], j)
                v = 1 + g_o[j] * ko + e
                return [ko, v * math.sin(th), v * math.cos(th), dd[j] * (ko - ko0) - e]

            sol = solve_ivp(f, (0, h[j]), [th, x, z, I], rtol=1e-11, atol=1e-13, method="DOP853")
            th, x, z, I = sol.y[:, -1]
            N = Fx * math.sin(th) + Fz * math.cos(th)
            e = (N - dtau) / (o.E * Ao)
            x, z, I = x + rigid[j] * (1 + e) * math.sin(th), z + rigid[j] * (1 + e) * math.cos(th), I - rigid[j] * e
        return x, z, th, I + dtau * C_i

    def res(u):
        x, z, _, con = run(u)
        return [x - u[0], z - u[1], con]

    x0, z0, _, _ = run([0.0, d.outer_length, 0.0])
    sol = root(res, [x0, z0, 0.0], method="hybr", options={"xtol": 1e-13})
    assert sol.success
    return np.array(run(sol.x)[:3])


# peak strains 1.2–2.5 % (ε_FS = 2 %): up to the strain capacity and past it
ROD_CASES = [(1.5, (0.6, 0.0), 0.0), (1.5, (-0.7, 0.2), 0.0), (1.5, (0.0, -1.0), 0.0), (-1.5, (0.3, 0.0), 4.0),
             (-1.5, (-0.4, -0.3), 0.0)]


@pytest.mark.parametrize("q, F, My", ROD_CASES)
def test_notched_pair_is_the_kirchhoff_rod(table1, q, F, My):
    d = table1
    ref = _rod(d, q, F, My)
    ch = stx.chain(d, q)  # the default element count
    un = np.array(stx.solve(ch, ld.LoadCase()).tip)
    st = stx.solve(ch, tip_case(fx=F[0], fz=F[1], my=My))
    assert st.strain.max() > 0.6 * d.strain_design  # loads of the order of the capacity
    defl = math.hypot(*(ref[:2] - un[:2]))
    # 1 % of the deflection (the bound) at the default k = 4: docs/loads.md's table has 0.004 %
    assert math.hypot(*(np.array(st.tip[:2]) - ref[:2])) < 1e-2 * defl


def test_element_count_converges(table1):
    """Error against the rod falls about fourfold per doubling of k (midpoint rule, O(1/k²))."""
    q, F = 1.5, (0.15, 0.0)
    ref = _rod(table1, q, F)
    err = []
    for k in (2, 4, 8, 16):
        st = stx.solve(stx.chain(table1, q, k=k), tip_case(fx=F[0]))
        err.append(math.hypot(*(np.array(st.tip[:2]) - ref[:2])))
    ratios = np.array(err[:-1]) / np.array(err[1:])
    assert np.all(ratios > 3.0), (err, ratios)


# --------------------------------------------------------------------------- compliance


@pytest.mark.parametrize("q", [0.0, 1.5, -1.5])
def test_compliance_symmetric_and_finite_differences(table1, q):
    ch = stx.chain(table1, q, k=8)
    st = stx.solve(ch, ld.LoadCase())
    K = cp.compliance(st, table1)
    C = K.C
    # Maxwell–Betti: 1e-6 relative; the midpoint rule on a bent element is not exactly conservative,
    # its asymmetry is 1e-7 of the largest entry at k = 8 (exact, 1e-16, on a straight pair)
    assert np.max(np.abs(C - C.T)) <= 1e-6 * np.max(np.abs(C))
    # central differences of the loaded solve, in plane; step 1e-5 N: truncation ~1e-10 relative
    h = 1e-5
    Cp = C[np.ix_((0, 2, 4), (0, 2, 4))]
    for col, (f, m) in enumerate([((h, 0, 0), 0.0), ((0, 0, h), 0.0), ((0, 0, 0), h)]):
        a = stx.solve(ch, tip_case(fx=f[0], fz=f[2], my=m)).tip
        b = stx.solve(ch, tip_case(fx=-f[0], fz=-f[2], my=-m)).tip
        fd = (np.array(a) - np.array(b)) / (2 * h)
        assert np.max(np.abs(fd - Cp[:, col])) <= 1e-4 * np.max(np.abs(Cp[:, col]))
    assert np.all(K.k_principal > 0)


def test_out_of_plane_straight_closed_form(table1):
    """loads.md: straight pair, out-of-plane tip force: F Σ_j [(L − s_j)³ − (L − s_j − h_j)³]/(3 EI'_j),
    s_j the notch base and L the tip, with rigid parts rigid."""
    d = table1
    rows = d.notches.rows
    EIp = sum(t.E * notch_section(t.section, d.cut, np.array(g)).I_sym
              for t, g in ((d.outer, [r.g_outer for r in rows]), (d.inner, [r.g_inner for r in rows])))
    s = np.array(d.notches.z_bases(d.base_length))
    h = np.array([r.h for r in rows])
    L = d.outer_length
    expect = np.sum(((L - s) ** 3 - (L - s - h) ** 3) / (3 * EIp))
    C = cp.compliance(stx.solve(stx.chain(d, 0.0, k=1), ld.LoadCase()), d).C
    # constant-curvature elements rotate about their midpoints (the midpoint rule of ∫ (L − s)² ds),
    # which drops Σ h³/12 per notch: at k = 64 that is below 1e-4 of the integral
    C64 = cp.compliance(stx.solve(stx.chain(d, 0.0, k=64), ld.LoadCase()), d).C
    assert abs(C64[1, 1] / expect - 1) < 1e-4
    assert C[1, 1] < C64[1, 1] < expect  # the midpoint rule errs low, less with more elements


# --------------------------------------------------------------------------- gravity


def test_gravity_weight_and_flip(table1):
    d = table1
    ch = stx.chain(d, 0.0, k=4)
    un = np.array(stx.solve(ch, ld.LoadCase()).tip)
    share = []
    for gx in (9.81, 98.1):
        du = np.array(stx.solve(ch, ld.LoadCase(gravity=(gx, 0.0, 0.0))).tip) - un
        dd = np.array(stx.solve(ch, ld.LoadCase(gravity=(-gx, 0.0, 0.0))).tip) - un
        assert du[0] > 1e-2 and dd[0] < -1e-2
        # flipped gravity flips the lateral deflection and the tip angle. The notch sections are not
        # mirror-symmetric (γ_o ≠ 0, eq 4), so the mismatch is second order: a share of the deflection
        # that grows with δ/L (measured 0.05 δ/L; bound 0.1 δ/L)
        bound = 0.1 * abs(du[0]) / d.outer_length
        assert abs(du[0] + dd[0]) <= bound * abs(du[0])
        assert abs(du[2] + dd[2]) <= bound * abs(du[2])
        share.append(abs(du[0] + dd[0]) / abs(du[0]))
    assert share[1] > 5 * share[0]  # second order: ten times the load, ~ten times the share
    up = stx.solve(ch, ld.LoadCase(gravity=(9.81, 0.0, 0.0)))
    # the base reaction is the weight: ρ (A_full (L − Σh) + Σ A_notch h) for both tubes
    rows = d.notches.rows
    h = np.array([r.h for r in rows])
    mass = 0.0
    for t, gs in ((d.outer, [r.g_outer for r in rows]), (d.inner, [r.g_inner for r in rows])):
        A = notch_section(t.section, d.cut, np.array(gs)).area
        mass += t.material.density * 1e-6 * (float(uncut_section(t.section).area) * (d.outer_length - h.sum())
                                              + np.sum(A * h))
    assert np.allclose(up.reaction[:3], [-mass * 9.81, 0, 0], rtol=1e-12, atol=0)


def test_uncut_pair_gravity_flip_exact_and_axial(table1):
    d = _uncut(table1, 60.0)
    ch = stx.chain(d, 0.0, k=8)
    a = stx.solve(ch, ld.LoadCase(gravity=(0.0, 0.0, 9.81 * 50)))
    # an axial load on a symmetric section bends nothing
    assert a.tip[0] == 0.0 and a.tip[2] == 0.0
    up = stx.solve(ch, ld.LoadCase(gravity=(9.81 * 50, 0.0, 0.0)))
    down = stx.solve(ch, ld.LoadCase(gravity=(-9.81 * 50, 0.0, 0.0)))
    assert abs(up.tip[0] + down.tip[0]) <= 1e-12 * abs(up.tip[0])
    assert abs(up.tip[1] - down.tip[1]) <= 1e-12 * up.tip[1]


def test_gravity_without_density_is_refused():
    d = resolve(load_design(ROOT / "templates" / "design1_square_base_first.json")).design  # colorfabb_ht
    ch = stx.chain(d, 0.0, k=1)
    with pytest.raises(ValueError, match="density_g_cm3"):
        stx.solve(ch, ld.LoadCase(gravity=(0.0, 0.0, -9.81)))


def test_arc_length_outside_is_refused(table1):
    ch = stx.chain(table1, 0.0, k=1)
    with pytest.raises(ValueError, match="outside the robot"):
        stx.solve(ch, ld.LoadCase(points=(ld.PointLoad(force=(0.1, 0, 0), s=ch.length + 1.0),)))


def test_point_load_at_the_tip_equals_tip_load(table1):
    ch = stx.chain(table1, 1.0, k=4)
    a = stx.solve(ch, tip_case(fx=0.05))
    b = stx.solve(ch, ld.LoadCase(points=(ld.PointLoad(force=(0.05, 0, 0), s=ch.length),)))
    assert np.allclose(a.tip, b.tip, rtol=0, atol=1e-12)
    # a load at the base moves nothing
    c = stx.solve(ch, ld.LoadCase(points=(ld.PointLoad(force=(0.05, 0, 0), s=1.0),)))
    assert np.allclose(c.tip, stx.solve(ch, ld.LoadCase()).tip, rtol=0, atol=1e-12)


def test_non_finite_loads_are_refused(table1):
    ch = stx.chain(table1, 0.0, k=1)
    for bad in (ld.LoadCase(points=(ld.PointLoad(force=(math.nan, 0, 0)),)),
                ld.LoadCase(points=(ld.PointLoad(force=(0, 0, 0), moment=(0, math.inf, 0)),)),
                ld.LoadCase(gravity=(0.0, math.nan, 0.0))):
        with pytest.raises(ValueError, match="finite"):
            stx.solve(ch, bad)

"""Out-of-plane response, torsion constants and load capacity (model/response.py, torsion.py,
checks/load_capacity.py), against closed forms and solutions written here."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_bvp
from scipy.optimize import brentq

from cppr_fab.app.design_file import load_design
from cppr_fab.checks import load_capacity as lc
from cppr_fab.model import loads as ld
from cppr_fab.model import response as rsp
from cppr_fab.model import statics as stx
from cppr_fab.model import torsion
from cppr_fab.model.design import resolve
from cppr_fab.model.sections import notch_section, uncut_section
from cppr_fab.model.values import NotchRow, NotchTable, TubeSection
from tests.helpers import ROOT


@pytest.fixture(scope="module")
def table1():
    return resolve(load_design(ROOT / "templates" / "table1_nitinol.json")).design


def test_closed_J_circle_is_the_polar_moment():
    sec = TubeSection(shape="circle", od=4.0, wall=0.2)
    r1, r2 = 2.0, 1.8
    assert torsion.closed_J(sec) == pytest.approx(math.pi / 2 * (r1**4 - r2**4), rel=1e-14)
    # thin-walled limit of Bredt (4 A_m² t / p_m = 2π r_m³ t) within the wall's share (t/r)²
    rm, t = 1.9, 0.2
    assert torsion.closed_J(sec) == pytest.approx(2 * math.pi * rm**3 * t, rel=(t / rm) ** 2)


def test_square_bredt_and_open_sections():
    sq = TubeSection(shape="square", od=6.0, wall=0.5)
    am = 5.5  # midline side
    assert torsion.closed_J(sq) == pytest.approx(4 * am**4 * 0.5 / (4 * am), rel=1e-14)
    # a flat cut to the centre plane of the square leaves a channel: the +x face and two half y-faces
    assert float(torsion.kept_midline(sq, "flat", 3.0)) == pytest.approx(am + 2 * am / 2, rel=1e-14)
    circ = TubeSection(shape="circle", od=4.0, wall=0.2)
    # radial cut of arc g: the kept midline is the sector's 2θ r_m, θ = π − g/(2 r1)
    g = 3.0
    assert float(torsion.notch_J(circ, "radial", g)) == pytest.approx(2 * (math.pi - g / 4.0) * 1.9 * 0.2**3 / 3,
                                                                     rel=1e-14)
    # a flat cut shallower than the wall keeps the section closed
    assert float(torsion.notch_J(circ, "flat", 0.1)) == torsion.closed_J(circ)
    # a flat cut to the centre keeps half the midline circle
    assert float(torsion.kept_midline(circ, "flat", 2.0)) == pytest.approx(math.pi * 1.9, rel=1e-14)


def test_y_extent():
    circ = TubeSection(shape="circle", od=4.0, wall=0.2)
    assert float(torsion.y_extent(circ, "flat", 1.0)) == 2.0
    assert float(torsion.y_extent(circ, "flat", 3.0)) == pytest.approx(math.sqrt(4 - 1), rel=1e-14)
    hexa = TubeSection(shape="hexagon", od=4.0, wall=0.3)
    e = hexa.half_extent
    assert float(torsion.y_extent(hexa, "flat", e + 0.5)) == pytest.approx(2.0 - 0.5 / math.sqrt(3), rel=1e-14)


def test_tip_torque_twist_and_out_of_plane_force(table1):
    d = table1
    ch = stx.chain(d, 0.0, k=1)
    rows = d.notches.rows
    GJ = sum(torsion.shear_modulus(t.E) * torsion.notch_J(t.section, d.cut, np.array(g))
             for t, g in ((d.outer, [r.g_outer for r in rows]), (d.inner, [r.g_inner for r in rows])))
    h = np.array([r.h for r in rows])
    T = 0.2
    r = rsp.respond(d, ch, ld.LoadCase(points=(ld.PointLoad(force=(0, 0, 0), moment=(0, 0, T)),)))
    # a straight pair under a tip torque: every notch twists by T h / GJ, the rigid parts not at all
    assert np.allclose(r.twist, T * h / GJ, rtol=1e-12, atol=0)
    assert r.rotation[2] == pytest.approx(T * np.sum(h / GJ), rel=1e-12)
    assert np.allclose(r.deflection, 0.0, atol=1e-15)
    # an out-of-plane tip force: the response's deflection equals the compliance's C_yy F
    from cppr_fab.model import compliance as cp

    C = cp.compliance(r.unloaded, d).C
    F = 1e-3
    r = rsp.respond(d, ch, ld.LoadCase(points=(ld.PointLoad(force=(0, F, 0)),)))
    assert r.deflection[1] == pytest.approx(C[1, 1] * F, rel=1e-12)
    assert r.rotation[0] == pytest.approx(C[3, 1] * F, rel=1e-12)
    assert r.reaction[1] == -F


def _uncut(d, L):
    row = NotchRow(h=L, g_outer=0.0, g_inner=0.0, phi_outer=math.pi)
    return dataclasses.replace(d, notches=NotchTable(c=0.0, rows=(row,)), base_length=0.0, tip_length=0.0)


def test_strain_capacity_of_an_uncut_pair_is_the_elastica(table1):
    """Capacity along +x of a cantilevered uncut pair: the base moment F·z_tip of the elastica
    (solved here with solve_bvp) gives ε_FS at the outer fibre, ε = M e / (E_o I_o + E_i I_i)."""
    L = 60.0
    d = _uncut(table1, L)
    EI = sum(t.E * float(uncut_section(t.section).I) for t in (d.outer, d.inner))
    e = d.outer.section.half_extent

    def base_strain(F):
        s = np.linspace(0, L, 201)
        a = F / EI
        sol = solve_bvp(lambda s, y: np.vstack([y[1], -a * np.cos(y[0]), np.cos(y[0])]),
                        lambda ya, yb: np.array([ya[0], yb[1], ya[2]]), s,
                        np.vstack([a * (L * s - s**2 / 2), a * (L - s), s]), tol=1e-10)
        return F * sol.y[2, -1] * e / EI  # the base moment F·z_tip (moment arm along z)

    F_ref = brentq(lambda F: base_strain(F) - d.strain_design, 1e-3, 1e3, xtol=1e-12)
    for k in (8, 32):
        ch = stx.chain(d, 0.0, k=k)
        # the bending strain at the BVP's load: the notch-end extrapolation of the element curvatures
        # leaves 1e-3 at k = 8 (measured 2e-4; O(1/k²))
        r = rsp.respond(d, ch, ld.LoadCase(points=(ld.PointLoad(force=(F_ref, 0, 0)),)))
        assert r.strain.max() == pytest.approx(d.strain_design, rel=1e-3)
    cap = lc.capacity(d, ch, (1, 0, 0, 0, 0, 0))
    # the capacity adds the largest axial strain (conservative, F sin θ / EA ≈ 1e-4 here): it lies
    # below the bending-only load, by less than 1 %
    assert F_ref * 0.99 < cap.warn < F_ref


def test_capacity_stops_at_the_limit_and_reports_it(table1):
    ch = stx.chain(table1, 1.5)
    cap = lc.capacity(table1, ch, (-1, 0, 0, 0, 0, 0))
    assert cap.governing in lc.FAIL_LIMITS
    assert cap.warn < cap.fail
    # the ratio of the warn limit is 1 at the reported magnitude, below it just before
    for f, sign in ((cap.warn * (1 - 1e-3), -1), (cap.warn * (1 + 1e-3), 1)):
        r = rsp.respond(table1, ch, ld.LoadCase(points=(ld.PointLoad(force=(-f, 0, 0)),)))
        assert sign * (lc.ratios(table1, ch, r)["strain_design"] - 1) > 0


# --------------------------------------------------------------------------- invariants

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as hst  # noqa: E402

_T1 = None


def _t1():
    global _T1
    if _T1 is None:
        _T1 = resolve(load_design(ROOT / "templates" / "table1_nitinol.json")).design
    return _T1


@settings(max_examples=25, deadline=None)
@given(q=hst.floats(-3.0, 2.9), w=hst.lists(hst.floats(-1.0, 1.0), min_size=6, max_size=6))
def test_small_loads_follow_the_compliance(q, w):
    """Any small tip wrench (forces ≤ 1e-4 N, moments ≤ 1e-3 N·mm) moves the tip by C·w to second
    order: the mismatch is below 1e-3 of |C w| plus the solve's round-off (1e-12 mm)."""
    from cppr_fab.model import compliance as cp

    d = _t1()
    ch = stx.chain(d, q)
    w = np.array(w) * np.array([1e-4] * 3 + [1e-3] * 3)
    r = rsp.respond(d, ch, ld.LoadCase(points=(ld.PointLoad(force=tuple(w[:3]), moment=tuple(w[3:])),)))
    C = cp.compliance(r.unloaded, d).C
    lin = C @ w
    got = np.concatenate([r.deflection, r.rotation])
    assert np.linalg.norm(got[:3] - lin[:3]) <= 1e-3 * np.linalg.norm(lin[:3]) + 1e-12
    assert np.linalg.norm(got[3:] - lin[3:]) <= 1e-3 * np.linalg.norm(lin[3:]) + 1e-12


@settings(max_examples=15, deadline=None)
@given(q=hst.floats(0.0, 2.9), f=hst.floats(-0.5, 0.5), s_share=hst.floats(0.0, 1.0))
def test_a_load_moves_with_its_point_and_the_reaction_balances_it(q, f, s_share):
    """Equilibrium of the whole robot: the base reaction is minus the load and minus its moment about
    the base origin at the loaded (deformed) point it acts on."""
    d = _t1()
    ch = stx.chain(d, q)
    s = s_share * ch.length
    st = stx.solve(ch, ld.LoadCase(points=(ld.PointLoad(force=(f, 0.0, 0.0), s=s),)))
    # the loaded point's deformed position from the chain's piece starts (an independent walk along
    # the pieces: straight pieces straight, elements circular arcs of their own turning)
    lay = stx.layout(ch, ld.LoadCase(points=(ld.PointLoad(force=(f, 0.0, 0.0), s=s),)))
    i, fr = int(lay.piece[0]), float(lay.frac[0])
    x0, z0, th0 = st.points[i]
    x1, z1, th1 = st.points[i + 1]
    a = (th1 - th0) * fr
    if abs(th1 - th0) < 1e-12:
        x, z = x0 + fr * (x1 - x0), z0 + fr * (z1 - z0)
    else:  # a circular arc through both ends: rotate the chord about the centre
        R = np.hypot(x1 - x0, z1 - z0) / (2 * np.sin((th1 - th0) / 2))
        cx, cz = x0 + R * np.cos(th0), z0 - R * np.sin(th0)
        x, z = cx - R * np.cos(th0 + a), cz + R * np.sin(th0 + a)
    assert st.reaction[0] == -f
    assert st.reaction[4] == pytest.approx(-(z * f), rel=1e-9, abs=1e-12)

"""The load capacity to every limit (checks/load_capacity.py, the vectorised Broyden load paths of
model/load_path.py) against computations it does not share: the loaded solve of statics.solve (MINPACK
hybr from the unloaded state, with its own load continuation) at the reported load and at 0.99× it,
with the limit's value worked out here from that state (peak strain, the notch's h_cr, the closure
curvature), and the out-of-plane closed form of a straight pair."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cppr_fab.app.design_file import load_design
from cppr_fab.checks import load_capacity as lc
from cppr_fab.model import load_path as lp
from cppr_fab.model import loads as ld
from cppr_fab.model import response as rsp
from cppr_fab.model import statics as stx
from cppr_fab.model import torsion
from cppr_fab.model.design import resolve
from tests.helpers import ROOT

#: the crossing's ratio is within lc.RTOL = 1e-7 of 1 on the search's own (Broyden, 1e-11 residual)
#: state; hybr's state at the same load differs by the two solves' tolerances (~1e-10): 1e-6 holds both
TOL = 1e-6


@pytest.fixture(scope="module")
def table1():
    return resolve(load_design(ROOT / "templates" / "table1_nitinol.json"))


@pytest.fixture(scope="module")
def rows(table1):
    """Capacity rows along ±x, ±y, ±z of the tip frame at q = 0 and at the design point."""
    d = table1.design
    return {q: lc.tip_frame_capacities(d, stx.chain(d, q))[0] for q in (0.0, float(table1.q))}


def _solve(d, ch, u, f, steps=8):
    """The responses at f and 0.99 f along the load path: hybr solves (statics.solve) in ``steps``
    even steps, each started from the last (large loads have more than one equilibrium: the
    capacity is that of the loading path), then 0.99 f from the state at f."""
    u = np.asarray(u, float)
    st = None
    for share in np.linspace(0.0, 1.0, steps + 1)[1:-1]:
        st = stx.solve(ch, ld.LoadCase(points=(ld.PointLoad(force=tuple(share * f * u)),)), start=st)
    r = rsp.respond(d, ch, ld.LoadCase(points=(ld.PointLoad(force=tuple(f * u)),)), start=st)
    return r, rsp.respond(d, ch, ld.LoadCase(points=(ld.PointLoad(force=tuple(0.99 * f * u)),)), start=r.state)


def _peak_strain(d, ch, r):
    """Bending (in and out of plane) plus the larger axial strain, from the state (docs/loads.md)."""
    p, st = ch.pairs, r.state
    j = ch.notch
    axial = max(float(np.max(np.abs(st.tau - st.N) / (p.E_o * p.area_o[j]))),
                float(np.max(np.abs(st.tau) / (p.E_i * p.area_i[j]))))
    return float(np.max(st.strain + r.strain_out)) + axial


@pytest.mark.parametrize("which", ["strain_design", "strain_max"])
def test_strain_limits_are_where_the_loaded_solve_reaches_them(table1, rows, which):
    d = table1.design
    limit = d.strain_design if which == "strain_design" else min(d.outer.material.strain_max,
                                                                 d.inner.material.strain_max)
    seen = 0
    for q, caps in rows.items():
        ch = stx.chain(d, q)
        for c in caps:
            f = c["limits_N"][which]
            if not f:  # None past the governing failure; 0 already exceeded unloaded (the design point)
                continue
            if c["direction"] == "-y":  # the mirror image of +y (same numbers, asserted here)
                assert c["limits_N"] == next(e["limits_N"] for e in caps if e["direction"] == "+y")
                continue
            seen += 1
            at, below = _solve(d, ch, c["vector"], f)
            assert _peak_strain(d, ch, at) / limit == pytest.approx(1.0, abs=TOL), c
            assert _peak_strain(d, ch, below) < limit, c
    assert seen >= 4  # strain_design: ±x, +y, +z at q = 0; strain_max: ±x, +y, ±z at the design point


def test_design_point_already_at_eps_fs_reports_zero(table1, rows):
    """Table I is designed to ε_FS at its design point: the axial strain of τ alone passes it."""
    d = table1.design
    ch = stx.chain(d, float(table1.q))
    assert _peak_strain(d, ch, rsp.respond(d, ch, ld.LoadCase())) > d.strain_design
    assert all(c["warn_N"] == 0.0 for c in rows[float(table1.q)])


def test_pair_buckling_under_tip_compression_is_southwell_s(table1, rows):
    """−z at q = 0 (a compressive tip force on the straight pair): the pair buckles as a whole long
    before any notch does. Independent: Southwell's method on hybr solves — the lateral compliance
    C_xx(P) = dx_tip/dF_x under the axial load P falls as a(P_cr − P) near P_cr; the line through
    1/C_xx at 0.90, 0.95 and 0.98 of the reported load meets zero at P_cr. The line's curvature over
    that range leaves ~0.5 %: 1 % tolerance."""
    d = table1.design
    ch = stx.chain(d, 0.0)
    c = next(c for c in rows[0.0] if c["direction"] == "-z")
    assert c["governing"] == "stability"
    assert c["limits_N"]["buckling"] is None and c["limits_N"]["strain_design"] is None
    f = c["fail_N"]
    Ps = np.array([0.90, 0.95, 0.98]) * f
    inv = []
    for P in Ps:
        x = [stx.solve(ch, ld.LoadCase(points=(ld.PointLoad(force=(s * 1e-6, 0.0, -P)),))).tip[0] for s in (1, -1)]
        inv.append(2e-6 / (x[0] - x[1]))
    slope, icept = np.polyfit(Ps, inv, 1)
    assert -icept / slope == pytest.approx(f, rel=0.01)


def test_notch_buckling_is_the_notch_h_cr_with_the_loaded_tension(table1, rows):
    """Pushed (q = −1.5) and loaded along −z of the tip frame with ε_max raised (a hypothetical
    material), a notch buckles first: at the reported load the most compressed notch's
    h_cr = π √(E I_min / P) (Sec. VI, P the loaded axial force: outer τ − N, inner −τ) equals its h."""
    d = table1.design
    big = {t: dataclasses.replace(getattr(d, t), material=dataclasses.replace(getattr(d, t).material, strain_max=0.9))
           for t in ("outer", "inner")}
    d = dataclasses.replace(d, **big)
    ch = stx.chain(d, -1.5)
    theta = stx.solve(ch, ld.LoadCase()).tip[2]
    u = -np.array([np.sin(theta), 0.0, np.cos(theta)])
    c = lc.capacity(d, ch, np.concatenate([u, np.zeros(3)]))
    assert c.governing == "buckling", c
    p = ch.pairs
    j = ch.notch

    # the pair folds over on this path (its tip turns by 4 rad): hybr follows it in 100 steps (in
    # 10 or 40 it jumps to another equilibrium); 0.99 × from the state at the reported load
    st = None
    for share in np.linspace(0.0, 1.0, 101)[1:]:
        st = stx.solve(ch, ld.LoadCase(points=(ld.PointLoad(force=tuple(share * c.fail * u)),)), start=st)
    below = ld.LoadCase(points=(ld.PointLoad(force=tuple(0.99 * c.fail * u)),))
    states = {c.fail: st, 0.99 * c.fail: stx.solve(ch, below, start=st)}

    def h_over_hcr(f):
        st = states[f]
        worst = 0.0
        for P, E, I in ((st.tau - st.N, p.E_o, p.Imin_o[j]), (-st.tau * np.ones(ch.E), p.E_i, p.Imin_i[j])):
            P = np.where(P > 0, P, np.nan)
            if np.any(np.isfinite(P)):
                worst = max(worst, float(np.nanmax(p.h[j] / (np.pi * np.sqrt(E * I / P)))))
        return worst

    # the search's ratio is (h / h_cr)²: h / h_cr is its square root, within half its tolerance
    assert h_over_hcr(c.fail) == pytest.approx(1.0, abs=TOL)
    assert h_over_hcr(0.99 * c.fail) < 1.0


def test_closure_when_the_strain_would_allow_more(table1):
    """With ε_max raised to 0.9 (a hypothetical material) +x at q = 0 fails by the outer notches closing:
    at the reported load the largest |κ_o| (γ̄_o + e_o) over the notches bending toward their cut is 1."""
    d = table1.design
    big = {t: dataclasses.replace(getattr(d, t), material=dataclasses.replace(getattr(d, t).material, strain_max=0.9))
           for t in ("outer", "inner")}
    d2 = dataclasses.replace(d, **big)
    ch = stx.chain(d2, 0.0)
    c = lc.capacity(d2, ch, (1, 0, 0, 0, 0, 0))
    assert c.governing == "closure" and c.limits["strain_max"] is None
    p, e = ch.pairs, d2.outer.section.half_extent

    # 68 N curls the pair up: in 8 or 20 hybr steps it lands on other equilibria, in 40 (and 100) on the path
    states = dict(zip((c.fail, 0.99 * c.fail), (r.state for r in _solve(d2, ch, (1, 0, 0), c.fail, steps=40))))

    def closing(f):
        st = states[f]
        toward = st.kappa * p.sign[ch.notch] > 0
        return float(np.max(np.where(toward, np.abs(st.kappa_o) * (p.gbar_o[ch.notch] + e), 0.0)))

    assert closing(c.fail) == pytest.approx(1.0, abs=TOL)
    assert closing(0.99 * c.fail) < 1.0


def test_out_of_plane_capacity_of_the_straight_pair_is_the_closed_form(table1, rows):
    """±y at q = 0: the pair stays straight, every notch element bends about x by F·(S − s_e) (s_e its
    midpoint); the strain is that moment × y_max / (E_o I_sym,o + E_i I_sym,i), plus no axial strain.
    ε_FS is reached at the largest of those: F = ε_FS / max_e[(S − s_e) · strain per moment]."""
    d = table1.design
    ch = stx.chain(d, 0.0)
    s_mid = ch.starts[ch.elem] + 0.5 * ch.lengths[ch.elem]
    per = torsion.out_of_plane_strain_per_moment(d)[ch.notch]
    F = d.strain_design / float(np.max((ch.length - s_mid) * per))
    for c in rows[0.0]:
        if c["direction"] in ("+y", "-y"):
            assert c["warn_N"] == pytest.approx(F, rel=1e-9)


def test_equilibrium_loss_reports_the_last_converged_load(table1, monkeypatch):
    """Where no static state is found the capacity is the last magnitude that converged, bracketed to
    EQ_RTOL (a solver that fails above 0.37 N stands in: dead loads on this elastic model always have an
    equilibrium — the pair stiffens as d κ_o → 1, eq 7 — so a real loss only comes from the solver)."""
    d = table1.design
    ch = stx.chain(d, 1.5)
    real_settle, real_solve = lp.settle, stx.solve

    def settle(P, idx, f, X0, H0, tol=lp.TOL):
        X, H, ok = real_settle(P, idx, f, X0, H0, tol)
        return X, H, ok & (np.abs(f) <= 0.37)

    def solve(ch, case, **kw):
        if max((abs(p.force[0]) for p in case.points), default=0.0) > 0.37:
            raise stx.EquilibriumLost(0.0, None)
        return real_solve(ch, case, **kw)

    monkeypatch.setattr(lp, "settle", settle)
    monkeypatch.setattr(stx, "solve", solve)
    cap = lc.capacity(d, ch, (1, 0, 0, 0, 0, 0))
    assert cap.governing == "equilibrium"
    assert 0.37 * (1 - lc.EQ_RTOL) <= cap.fail <= 0.37
    assert cap.limits["equilibrium"] == cap.fail

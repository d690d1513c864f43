"""The as-built terms (model/as_built.py), each against an independent computation.

- Off by default: the terms at zero (or the design's own modulus ratio) give today's tracking
  points for every template and the two-segment robot's segments, to 1e-12 mm.
- Clearance: on equal notches eq 8 fixes κ_o = q / (d Σh), so δ_eff lowers κ_o by exactly
  δ_eff / (|d| + δ_eff) — the number C104 reports for the design's own clearance.
- Depth offset and modulus ratio: the same as a design file whose depths (or E_i) were changed.
- Friction: a separately written solver (scalar Brent on τ_1, eq 7 inverted by Brent at each
  notch, capstan factor exp(∓μ κ_o h) applied in a plain loop); the two directions' order; the band.
- Pushed first notch: ρ = 1 is notch 1 free (a root find on Σ d h κ_o(τ) with every notch active).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from cppr_fab.app.design_file import load_design, parse_design
from cppr_fab.checks.actuation import sweep
from cppr_fab.checks.clearance import run as clearance_run
from cppr_fab.checks.rules import CheckSettings
from cppr_fab.model import as_built as ab
from cppr_fab.model import mechanics as mech
from cppr_fab.model.design import resolve
from cppr_fab.model.tracking import tracking_points
from helpers import ROBOT_TEMPLATES, ROOT, TEMPLATES, uniform_design

TABLE1 = ROOT / "templates" / "table1_nitinol.json"


def _resolved(path):
    return resolve(load_design(path))


def _qs(r, k=9):
    """Pull and push actuations inside the model's reach: ±0.9 of the design point's q."""
    return np.linspace(-0.9 * r.q, 0.9 * r.q, k)


@pytest.mark.parametrize("path", TEMPLATES, ids=lambda p: p.stem)
def test_nominal_terms_give_todays_tracking_points(path):
    r = _resolved(path)
    d, q = r.design, _qs(r)
    today = tracking_points(d, q, "notch1")  # as_built.tracking's frame: eq 13's
    zeros = ab.AsBuilt(clearance=0.0, friction=0.0, depth_offset_outer=0.0, depth_offset_inner=0.0,
                       modulus_ratio=d.inner.E / d.outer.E, first_notch_release=0.0)
    for terms in (ab.AsBuilt(), zeros):
        for direction in (ab.OUT, ab.BACK):
            got = ab.tracking(d, q, terms, direction)
            for a, b in ((got.x, today.x), (got.z, today.z), (got.angle, today.angle)):
                assert np.max(np.abs(a - b)) <= 1e-12  # same arithmetic: only round-off may differ


@pytest.mark.parametrize("path", ROBOT_TEMPLATES, ids=lambda p: p.stem)
def test_nominal_terms_on_robot_segments(path):
    from cppr_fab.app.robot_file import load_robot
    from cppr_fab.model.robot import resolve_robot

    for seg in resolve_robot(load_robot(path)).segments:
        q = _qs(seg.resolved, 5)
        today = mech.shape(seg.pairs, mech.solve_q(seg.pairs, q), seg.design.tip_length)
        got = ab.tracking(seg.design, q, ab.AsBuilt(), ab.BACK, base=seg.pairs)
        assert np.max(np.abs(got.x - today.x)) <= 1e-12 and np.max(np.abs(got.z - today.z)) <= 1e-12


def test_mu_zero_both_directions_coincide_exactly():
    r = _resolved(TABLE1)
    q = _qs(r)
    terms = ab.AsBuilt(friction=0.0, first_notch_release=0.3)  # the base-to-tip solve, no friction
    out, back = (ab.tracking(r.design, q, terms, s) for s in (ab.OUT, ab.BACK))
    assert np.array_equal(out.x, back.x) and np.array_equal(out.z, back.z)


def test_sequential_solver_matches_solve_q_without_friction():
    # ρ only acts under push: for q > 0 the base-to-tip solve must give solve_q's state
    r = _resolved(TABLE1)
    q = np.linspace(0.1, 0.9 * r.q, 6)
    p = mech.notch_pairs(r.design)
    a, b = ab.solve(p, q, ab.AsBuilt(first_notch_release=0.5)), mech.solve_q(p, q)
    assert np.max(np.abs(a.kappa_o - b.kappa_o)) <= 1e-12 * np.max(np.abs(b.kappa_o))  # Newton to round-off
    assert np.max(np.abs(a.tau - b.tau)) <= 1e-10 * np.max(np.abs(b.tau))


# --------------------------------------------------------------------------- clearance


@pytest.mark.parametrize("section", ["circle", "square", "hexagon"])
def test_clearance_reproduces_c104_curvature_loss(section):
    d = parse_design(uniform_design(6, section=section, g_o=3.5 if section == "circle" else 4.5,
                                    g_i=3.0 if section == "circle" else 3.6))
    r = resolve(d)
    c104 = next(c for c in clearance_run(r, sweep(r), CheckSettings()) if c.code == "C104")
    delta = dict(c104.extra)["delta_mm"]  # C104's own clearance: the fine-chord gap of C101
    p = mech.notch_pairs(d)
    pc = ab.pairs(d, ab.AsBuilt(clearance=delta))
    for q in (0.2 * r.q, 0.8 * r.q, -0.5 * r.q):
        k0 = mech.solve_q(p, [q]).kappa_o[0, -1]
        k1 = ab.solve(pc, [q], ab.AsBuilt(clearance=delta)).kappa_o[0, -1]
        assert 1 - k1 / k0 == pytest.approx(c104.value, rel=1e-9)  # eq 8 holds exactly on equal notches


def test_clearance_lengthens_d_on_the_backbone_side():
    d = _resolved(TABLE1).design
    p, pc = mech.notch_pairs(d), ab.pairs(d, ab.AsBuilt(clearance=0.05))
    assert np.allclose(np.abs(pc.d) - np.abs(p.d), 0.05, rtol=0, atol=1e-15)
    assert np.array_equal(pc.gamma_o, p.gamma_o)  # the centreline (outer tube) stays put


# --------------------------------------------------------------------------- depth offset, modulus


def _shifted(path, dg_o, dg_i, E_i=None):
    import json

    data = json.loads(path.read_text())
    for row in data["notches"]["rows"]:
        row["g_outer"] += dg_o
        row["g_inner"] += dg_i
    if E_i is not None:
        data["inner_tube"]["material"] = {"name": "custom", "E_GPa": E_i / 1000.0, "strain_max": 0.08}
    return parse_design(data)


def test_depth_offset_is_a_design_with_deeper_cuts():
    d = load_design(TABLE1)
    q = np.linspace(-2.5, 2.5, 7)
    want = tracking_points(_shifted(TABLE1, 0.03, -0.02), q, "notch1")
    got = ab.tracking(d, q, ab.AsBuilt(depth_offset_outer=0.03, depth_offset_inner=-0.02))
    assert np.max(np.abs(got.x - want.x)) <= 1e-12 and np.max(np.abs(got.z - want.z)) <= 1e-12


def test_depth_offset_bounds_keep_every_cut_in_its_tube():
    from cppr_fab.model.sections import cut_limits

    d = load_design(TABLE1)
    lim = ab.limits(d)
    for key, tube in (("outer", d.outer), ("inner", d.inner)):
        lo, hi = lim[f"depth_offset_{key}"]
        g = np.array([getattr(row, f"g_{key}") for row in d.notches.rows])
        _, gmax = cut_limits(tube.section, d.cut)
        assert np.all(g + lo > 0) and np.all(g + hi < gmax)
        assert min(g + lo) < 1e-5 and max(g + hi) > gmax - 1e-5  # and reach the limits
        ab.pairs(d, ab.AsBuilt(**{f"depth_offset_{key}": hi}))  # still a valid section
        bad = ab.AsBuilt(**{f"depth_offset_{key}": hi + 1e-3})
        assert [b[0] for b in ab.check(d, bad)] == [f"depth_offset_{key}"]


def test_modulus_ratio_is_a_design_with_that_inner_modulus():
    d = load_design(TABLE1)
    q = np.linspace(-2.5, 2.5, 7)
    ratio = 0.8
    want = tracking_points(_shifted(TABLE1, 0.0, 0.0, E_i=ratio * d.outer.E), q, "notch1")
    got = ab.tracking(d, q, ab.AsBuilt(modulus_ratio=ratio))
    assert np.max(np.abs(got.x - want.x)) <= 1e-12 and np.max(np.abs(got.z - want.z)) <= 1e-12


# --------------------------------------------------------------------------- friction


def _by_hand_friction(p, q, mu, s):
    """κ_o per notch at q: Brent on τ_1; at each notch Brent on eq 7 for κ_o, then the capstan factor."""

    def kappas(t1):
        t, out = t1, []
        for j in range(p.n):
            if j == 0 and t1 < 0:
                k = 0.0  # the paper's blocked notch 1 under push
            else:
                pj = ab._column(p, j)
                # eq 7 needs d κ_o < 1 and is monotone there; no notch reaches d κ_o = −100
                lo, hi = sorted((0.999999 / p.d[j], -100.0 / p.d[j]))
                k = brentq(lambda k: mech.tension_from_kappa_o(pj, k)[0] - t, lo, hi, xtol=1e-300, rtol=1e-15)
            out.append(k)
            t = t * math.exp(-s * mu * abs(k) * p.h[j])
        return np.array(out)

    t0 = mech.solve_q(p, [q]).tau[0]
    lo, hi = sorted((0.2 * t0, 5 * t0))
    t1 = brentq(lambda t: kappas(t) @ (p.d * p.h) - q, lo, hi, xtol=1e-300, rtol=1e-15)
    return t1, kappas(t1)


@pytest.mark.parametrize("q", [-2.0, 0.7, 2.5])
@pytest.mark.parametrize("s", [ab.OUT, ab.BACK])
def test_friction_against_a_separate_solver(q, s):
    d = load_design(TABLE1)
    p = mech.notch_pairs(d)
    terms = ab.AsBuilt(friction=0.2)
    st = ab.solve(p, [q], terms, s)
    t1, k = _by_hand_friction(p, q, 0.2, s)
    assert st.tau[0] == pytest.approx(t1, rel=1e-10)  # both at round-off of a well-conditioned root
    assert np.max(np.abs(st.kappa_o[0] - k)) <= 1e-10 * np.max(np.abs(k))


@pytest.mark.parametrize("path", TEMPLATES, ids=lambda p: p.stem)
def test_friction_outward_needs_more_tension_and_the_band_grows_with_q(path):
    r = _resolved(path)
    d = r.design
    p = mech.notch_pairs(d)
    terms = ab.AsBuilt(friction=0.1)
    for sign in (+1, -1):
        q = sign * np.linspace(0.1, 0.9, 9) * r.q
        out, back = ab.solve(p, q, terms, ab.OUT), ab.solve(p, q, terms, ab.BACK)
        assert np.all(np.abs(out.tau) > np.abs(back.tau))  # moving outward needs more tension
        free = 0 if sign > 0 else 1  # the first notch free to bend
        assert np.all(np.abs(out.kappa_o[:, free]) > np.abs(back.kappa_o[:, free]))  # base bends more outward
        to, tb = (mech.shape(p, st, d.tip_length) for st in (out, back))
        band = np.hypot(to.x[:, -1] - tb.x[:, -1], to.z[:, -1] - tb.z[:, -1])
        assert np.all(np.diff(band) > 0) and band[0] > 0  # wider with |q|
    zero = [ab.solve(p, [0.0], terms, s).kappa_o for s in (ab.OUT, ab.BACK)]
    assert np.array_equal(zero[0], zero[1]) and not zero[0].any()  # straight at q = 0 either way


def test_friction_band_grows_with_mu():
    r = _resolved(TABLE1)
    p = mech.notch_pairs(r.design)
    q = [0.8 * r.q]
    widths = []
    for mu in (0.02, 0.05, 0.1, 0.2):
        sh = [mech.shape(p, ab.solve(p, q, ab.AsBuilt(friction=mu), s), 0.0) for s in (ab.OUT, ab.BACK)]
        widths.append(abs(sh[0].x[0, -1] - sh[1].x[0, -1]))
    assert np.all(np.diff(widths) > 0)


# --------------------------------------------------------------------------- pushed first notch


def test_released_first_notch_is_notch_one_free():
    d = load_design(TABLE1)
    p = mech.notch_pairs(d)
    q = -2.0
    w = p.d * p.h
    t = brentq(lambda t: mech.kappa_o_from_tension(p, [t])[0] @ w - q, -1e4, 0.0, xtol=1e-300, rtol=1e-15)
    st = ab.solve(p, [q], ab.AsBuilt(first_notch_release=1.0))
    assert st.kappa_o[0] == pytest.approx(mech.kappa_o_from_tension(p, [t])[0], rel=1e-10)
    held = ab.solve(p, [q], ab.AsBuilt(first_notch_release=0.5))
    assert 0 < held.kappa_o[0, 0] / st.kappa_o[0, 0] < 1  # partly released: between blocked and free


# --------------------------------------------------------------------------- the calibration block


def test_block_round_trip():
    terms = ab.AsBuilt(clearance=0.1, friction=0.05, depth_offset_outer=0.01, depth_offset_inner=-0.01,
                       modulus_ratio=0.9, first_notch_release=0.2)
    assert ab.from_block(ab.to_block(terms)) == terms
    assert ab.from_block(None) == ab.AsBuilt() and ab.to_block(ab.AsBuilt())["clearance_mm"] == 0.0


# --------------------------------------------------------------------------- invariants


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=40, deadline=None)
@given(mu=st.floats(0.0, 0.5), delta=st.floats(0.0, 0.09), dg=st.floats(-0.2, 0.2), rho=st.one_of(st.just(0.0), st.floats(0.01, 1.0)),
       share=st.floats(-0.95, 0.95).filter(lambda v: abs(v) > 1e-3), back=st.booleans())
def test_every_solution_holds_eq8_eq7_and_the_capstan_law(mu, delta, dg, rho, share, back):
    """Whatever the terms, the state satisfies q = Σ d h κ_o (eq 8), each notch's eq 7 at its own
    tension, and |τ_{j+1}| / |τ_j| = exp(∓μ |κ_o,j h_j|) — recomputed here from κ_o alone."""
    d = load_design(TABLE1)
    terms = ab.AsBuilt(clearance=delta, friction=mu, depth_offset_outer=dg, depth_offset_inner=dg,
                       first_notch_release=rho)
    p = ab.pairs(d, terms)
    q = share * (3.0 if share > 0 else 3.2)  # Table I's range
    s = ab.BACK if back else ab.OUT
    stt = ab.solve(p, [q], terms, s)
    ko = stt.kappa_o[0]
    assert float(ko @ (p.d * p.h)) == pytest.approx(q, rel=1e-10, abs=1e-13)
    tau = [stt.tau[0]]
    for j in range(p.n - 1):
        tau.append(tau[-1] * math.exp(-s * mu * abs(ko[j]) * p.h[j]))
    own = np.array([mech.tension_from_kappa_o(ab._column(p, j), ko[j:j + 1])[0] for j in range(p.n)])
    free = slice(0, None) if q > 0 or rho > 0 else slice(1, None)
    if q < 0 and rho > 0:  # notch 1 released: it carries ρ × the free curvature of its tension
        own[0] = mech.tension_from_kappa_o(ab._column(p, 0), ko[0:1] / rho)[0]
    assert np.allclose(own[free], np.array(tau)[free], rtol=1e-9, atol=1e-12)

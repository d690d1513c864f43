"""Mechanics and forward kinematics (eqs 2–13, 16–17) against independent computations."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from cppr_fab.model import mechanics as mech
from cppr_fab.app.design_file import parse_design
from helpers import template, uniform_design


def pairs_of(data: dict) -> mech.NotchPairs:
    return mech.notch_pairs(parse_design(data))


@pytest.fixture(scope="module")
def table1():
    return pairs_of(template("table1_nitinol"))


def test_signed_offsets_follow_eq_1_to_3(table1):
    p = table1
    # φ_o = π for notches 1–5 (γ_o < 0 < γ_i), φ_o = 0 for 6–10 (eq 2: opposite sides)
    assert np.all(p.gamma_o[:5] < 0) and np.all(p.gamma_i[:5] > 0)
    assert np.all(p.gamma_o[5:] > 0) and np.all(p.gamma_i[5:] < 0)
    np.testing.assert_allclose(p.d, p.gamma_i - p.gamma_o, rtol=0, atol=0)
    np.testing.assert_allclose(np.abs(p.d), p.gbar_o + p.gbar_i, rtol=1e-15)


def test_closed_form_kappa_o_solves_eq_7_like_a_scalar_root_find(table1):
    p = table1
    for tau in (-6.0, -0.3, 0.2, 3.0, 9.0):
        ko = mech.kappa_o_from_tension(p, [tau])[0]
        for j in range(p.n):
            # independent: bracket eq 7 between 0 and the singularity d κ_o = 1
            def f(k, j=j):
                return (p.EI_o[j] * k + p.EI_i[j] * k / (1 - p.d[j] * k)) / p.d[j] - tau

            # d κ_o has the sign of τ; under pull it is bounded by the singularity d κ_o = 1
            far = 0.999999 / p.d[j] if tau > 0 else -50.0 / p.d[j]
            lo, hi = sorted((0.0, far))
            ref = brentq(f, lo, hi, xtol=1e-16, rtol=1e-15)
            assert ko[j] == pytest.approx(ref, rel=1e-10, abs=1e-15)


def test_eq8_holds_and_tension_is_common_at_every_solution(table1):
    p = table1
    q = np.linspace(-6.0, 6.0, 41)
    s = mech.solve_q(p, q)
    # eq 8 recomputed independently of the solver, to 1e-9 mm (the bound)
    q_back = np.einsum("j,mj->m", p.d * p.h, s.kappa_o)
    np.testing.assert_allclose(q_back, q, rtol=0, atol=1e-9)
    # eq 7 at each free notch gives the same τ (no friction)
    tau_j = mech.tension_from_kappa_o(p, s.kappa_o)
    free = np.ones_like(tau_j, bool)
    free[q < 0, 0] = False
    spread = np.where(free, tau_j - s.tau[:, None], 0.0)
    assert np.max(np.abs(spread)) <= 1e-9 * max(1.0, np.max(np.abs(s.tau)))


def test_uniform_pattern_bends_with_one_constant_curvature():
    p = pairs_of(uniform_design(8))
    s = mech.solve_q(p, [0.5, 1.5, 3.0])
    for row in s.kappa:
        assert np.ptp(row) <= 1e-12 * abs(row[0])
    # ...and the tip turns by n κ l
    sh = mech.shape(p, s)
    np.testing.assert_allclose(sh.theta[:, -1], np.sum(s.kappa * s.l, axis=1), rtol=1e-13)


def test_small_q_matches_the_linearised_model(table1):
    p = table1
    # linear model (κ_o ≈ κ_i ≈ κ, eq 18): κ_j = α_j τ, q = τ Σ d² h / (EI_o + EI_i)
    alpha = p.d / (p.EI_o + p.EI_i)
    qs = np.array([1e-2, 1e-3, 1e-4])
    s = mech.solve_q(p, qs)
    tau_lin = qs / np.sum(p.d * p.h * alpha)
    err = np.abs(s.tau / tau_lin - 1)
    # the nonlinearity is first order in κ γ: the relative error falls linearly with q
    assert err[-1] < 1e-4
    rate = np.polyfit(np.log(qs), np.log(err), 1)[0]
    assert 0.9 < rate < 1.1
    np.testing.assert_allclose(s.kappa[-1], alpha * tau_lin[-1], rtol=2e-4)


def test_pull_and_push_give_the_asymmetric_workspace(table1):
    p = table1
    s = mech.solve_q(p, [-4.0, 4.0])
    sh = mech.shape(p, s)
    # pushing holds notch 1 straight (first-notch rule) and its length unchanged
    assert s.kappa_o[0, 0] == 0 and s.l[0, 0] == p.h[0]
    assert s.kappa_o[1, 0] != 0
    # eq 10: the centreline over a notch shortens under pull (h ≥ l, Sec. III-C) and lengthens under
    # push, so the two directions reach differently far
    assert np.all(s.l[1] < p.h) and np.all(s.l[0, 1:] > p.h[1:])
    assert abs(sh.x[1, -1]) - abs(sh.x[0, -1]) > 1.0  # mm; the paper's Fig. 8 shows the same skew


def _frames_by_matrix_products(p, kappa, l, tip_length=0.0):
    """Eq 13 written literally: T = Π_j T_bend(κ_j, l_j) T_rigid(c)."""
    T = np.eye(4)
    out = [T.copy()]
    n = len(kappa)
    for j in range(n):
        a = kappa[j] * l[j]
        Tb = np.eye(4)
        Tb[:3, :3] = [[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]]
        if abs(kappa[j]) > 0:
            Tb[:3, 3] = [(1 - np.cos(a)) / kappa[j], 0, np.sin(a) / kappa[j]]
        else:
            Tb[:3, 3] = [0, 0, l[j]]
        Tr = np.eye(4)
        Tr[2, 3] = p.c + (tip_length if j == n - 1 else 0.0)
        T = T @ Tb @ Tr
        out.append(T.copy())
    return np.array(out)


def test_shape_equals_literal_product_of_transforms(table1):
    p = table1
    s = mech.solve_q(p, [-3.0, 0.0, 2.5])
    sh = mech.shape(p, s, tip_length=1.5)
    frames = sh.frames()
    for k in range(3):
        ref = _frames_by_matrix_products(p, s.kappa[k], s.l[k], tip_length=1.5)
        np.testing.assert_allclose(frames[k], ref, atol=1e-12)


def test_edge_strains_use_exact_tube_curvatures(table1):
    p = table1
    s = mech.solve_q(p, [3.0])
    eps = mech.edge_strains(p, s)[0]
    # eq 4 directly from the centreline κ
    ko = s.kappa[0] / (1 - p.gamma_o * s.kappa[0])
    ki = s.kappa[0] / (1 - p.gamma_i * s.kappa[0])
    np.testing.assert_allclose(eps[:, 0], np.abs(ko) * p.e_back_o, rtol=1e-12)
    np.testing.assert_allclose(eps[:, 3], np.abs(ki) * p.e_cut_i, rtol=1e-12)


def test_table1_reaches_two_percent_near_plus_four_mm(table1):
    """The paper actuated its Table I prototype to ±4 mm at its 2 % strain limit."""
    tau = mech.tension_at_strain(table1, 0.02, +1)
    q = mech.state_from_tension(table1, [tau]).q[0]
    assert q == pytest.approx(4.0, abs=0.1)  # mm; "about q = +4 mm"
    s = mech.solve_q(table1, [4.0])
    # E = 67 GPa was chosen so the computed force matches the paper's 7 N
    assert s.tau[0] == pytest.approx(7.0, rel=0.02)


def test_pull_beyond_the_model_limit_is_refused(table1):
    with pytest.raises(ValueError, match="pull limit"):
        mech.solve_q(table1, [float(np.sum(table1.h)) + 1.0])


@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(2, 12),
    g_o=st.floats(2.5, 3.8),
    g_i=st.floats(2.2, 3.3),
    frac=st.floats(-0.9, 0.9),
    section=st.sampled_from(["circle", "square", "hexagon"]),
)
def test_solution_invariants_hold_for_random_designs(n, g_o, g_i, frac, section):
    data = uniform_design(n, section=section, g_o=g_o, g_i=g_i)
    if section != "circle":
        data["outer_tube"] = {"od": 6.0, "wall": 0.5}
        data["inner_tube"] = {"od": 4.6, "wall": 0.5}
        data["notches"]["rows"] = [{"h": 2.0, "g_outer": g_o + 1.0, "g_inner": g_i + 0.5, "phi_outer": "pi"}] * n
    p = pairs_of(data)
    q = frac * 0.5 * float(np.sum(p.h))
    s = mech.solve_q(p, [q])
    assert np.einsum("j,j->", p.d * p.h, s.kappa_o[0]) == pytest.approx(q, abs=1e-9)
    # strictly monotone q(τ): larger q, larger τ
    s2 = mech.solve_q(p, [q + 0.01])
    assert s2.tau[0] > s.tau[0]


def test_solve_q_at_rest_tiny_and_near_the_pull_limit(table1):
    # the tension root is bracketed on the side of 0 that q is on: q = 0 gives τ = 0 exactly, tiny q of
    # either sign a tiny τ of that sign, and a pull close to Σh (where τ grows without bound) is reached
    p = table1
    q_sup = float(np.sum(p.h))
    q = np.array([0.0, 1e-12, -1e-12, 0.5 * q_sup, 0.95 * q_sup])
    s = mech.solve_q(p, q)
    assert s.tau[0] == 0.0 and np.all(s.kappa[0] == 0.0)
    assert s.tau[1] > 0 > s.tau[2]
    assert np.all(np.diff(s.tau[[0, 3, 4]]) > 0)
    # eq 8 back, independently of the solver: τ is found to a few ulp, so q to ~1e-15 relative
    q_back = np.einsum("j,mj->m", p.d * p.h, s.kappa_o)
    np.testing.assert_allclose(q_back, q, rtol=1e-13, atol=1e-24)


@pytest.mark.parametrize("direction", [+1, -1])
def test_tension_at_strain_matches_a_scalar_root_on_its_side(table1, direction):
    # the peak strain grows with |τ| both ways, so the limit is reached once on each side; an
    # independent brentq on that side's bracket (0 to 100 N, far beyond the 7 N of the paper)
    p = table1
    eps = 0.02

    def f(tau):
        return mech.peak_strain(p, mech.state_from_tension(p, [tau]))[0] - eps

    ref = brentq(f, 0.0, direction * 100.0, xtol=1e-14, rtol=1e-15)
    tau = mech.tension_at_strain(p, eps, direction)
    assert np.sign(tau) == direction
    assert tau == pytest.approx(ref, rel=1e-12)
    assert f(tau) + eps == pytest.approx(eps, rel=1e-12)


@settings(max_examples=40, deadline=None)
@given(frac=st.floats(-0.99, 0.999), share=st.floats(0.0, 3.0), phi=st.sampled_from(["pi", 0]))
def test_eq7_tension_bracket_holds_the_root_also_when_coupled(table1, frac, share, phi):
    # the closed-form bracket of solve_q must hold the root for any q the model reaches, with or
    # without the later segments' transmission stiffness EI_t (here up to 3× the pair's own EI)
    import dataclasses

    p = dataclasses.replace(table1, EI_t=share * (table1.EI_o + table1.EI_i)) if share > 0 else table1
    if phi == 0:  # every notch the other way round: sign −1, d < 0
        p = dataclasses.replace(p, sign=-p.sign, gamma_o=-p.gamma_o, gamma_i=-p.gamma_i, d=-p.d)
    q_sup = float(np.sum(p.h))
    q = np.array([frac * (q_sup if frac > 0 else float(np.sum(p.h[1:])))])
    lo, hi = mech._tension_bracket(p, q)
    assert mech.q_of_tension(p, lo)[0][0] <= q[0] <= mech.q_of_tension(p, hi)[0][0]
    s = mech.solve_q(p, q)
    assert np.einsum("j,j->", p.d * p.h, s.kappa_o[0]) == pytest.approx(q[0], rel=1e-12, abs=1e-15)


def test_solve_q_falls_back_to_the_bracketed_solver(table1, monkeypatch):
    # Newton on (κ_o, τ) from the linear solution is the fast path; every τ it returns is checked
    # against the eq 7 bracket and its convergence, and any that fail are solved again by scipy's
    # bracketing find_root. Force that path.
    q = np.linspace(-4.0, 4.0, 9)
    want = mech.solve_q(table1, q)
    monkeypatch.setattr(mech, "_joint_newton", lambda p, q: (np.full(q.shape, np.nan), np.full((q.size, p.n), np.nan),
                                                             np.zeros(q.size, bool)))
    got = mech.solve_q(table1, q)
    np.testing.assert_allclose(got.tau, want.tau, rtol=1e-13, atol=1e-15)
    q_back = np.einsum("j,mj->m", table1.d * table1.h, got.kappa_o)
    np.testing.assert_allclose(q_back, q, rtol=1e-13, atol=1e-24)

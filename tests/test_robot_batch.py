"""Every load case at every joint sample solved together (model/robot_batch.py) against the plain
per-case solve (robot_loads.solve_x / robot_response.respond, one case at one joint set), and the
robot's C801–C804 from the batched path against the same checks fed by the per-case path."""

from __future__ import annotations

import numpy as np
import pytest

from cppr_fab.app.robot_file import parse_robot
from cppr_fab.checks import robot_load_cases as rlc
from cppr_fab.checks.loads import CHECK_K
from cppr_fab.model import loads as ld
from cppr_fab.model import robot_batch as rb
from cppr_fab.model import robot_loads as rl
from cppr_fab.model import robot_response as rresp
from cppr_fab.model import statics as stx
from cppr_fab.model.robot import resolve_robot
from cppr_fab.model.workspace import sample_joints

from helpers import template

# joint sets with three free patterns (q_k < 0 holds pair k's first notch straight): three stacks,
# one of two samples
JOINTS = [(0.0, [1.0, 1.0], [0.0, 1.0]), (3.0, [-1.2, 2.0], [0.4, -0.7]), (1.5, [0.8, -1.5], [-1.0, 2.0]),
          (2.0, [0.5, 0.6], [1.0, -0.5])]
CASES = [ld.LoadCase(points=(ld.PointLoad(force=(0.05, 0.0, 0.0)),), name="tip"),
         # at 130 mm the load rides the distal segment: its own arc differs per sample (no shared point)
         ld.LoadCase(points=(ld.PointLoad(force=(0.0, 0.08, -0.05), moment=(0.5, 0.0, 0.2), s=130.0),
                             ld.PointLoad(force=(0.0, -0.02, 0.0), s=60.0)), name="mid"),
         ld.LoadCase(points=(ld.PointLoad(force=(0.0, 0.0, -0.1)),), gravity=(0.0, -9.81, 0.0), name="tool"),
         ld.LoadCase(name="none")]
TOL = 1e-11  # the solvers' bound on the scaled residual (1/mm, mm)


@pytest.fixture(scope="module")
def sec5():
    return resolve_robot(parse_robot(template("sec5_two_segment_nitinol")))


@pytest.fixture(scope="module")
def setups(sec5):
    return [rl.setup(sec5, z0, q, th, k=CHECK_K) for z0, q, th in JOINTS]


@pytest.fixture(scope="module")
def batched(setups):
    return rresp.respond_many(setups, CASES)


def _gap(x, ref, x0):
    """Largest difference of two solutions as a share of the load's effect on the unknowns."""
    return float(np.max(np.abs(x - ref)) / np.max(np.abs(ref - x0)))


# Both solutions bring the same residual below TOL; the scaled system's Jacobian amplifies that by
# at most ~1e3 here (largest |J⁻¹| entry), so they may differ by ~1e-8 of the load's effect: 1e-6
# leaves margin and still fails by orders for a linearised (one-step) answer (test below).
GAP = 1e-6


def test_every_item_is_the_per_case_solve(setups, batched):
    for su, got in zip(setups, batched):
        x0 = rl.unloaded_x(su)
        for case, r in zip(CASES, got):
            lo = rl.loads(su, case)
            ref = rl.solve_x(su, lo)
            if case.is_zero:
                assert np.array_equal(r.x, x0)
                continue
            # the batched answer satisfies the per-case equations themselves (its own layout unused)
            assert float(np.max(np.abs(rl.residual(su, lo, r.x[None])))) <= TOL
            assert _gap(r.x, ref, x0) < GAP, case.name


def test_the_stacked_solve_itself_settles_every_item(setups):
    """The chord iteration alone (no per-case fallback) settles every item of both stacks here, at the
    per-case answer: what the fast path is for."""
    groups: dict = {}
    for su in setups:
        groups.setdefault(rb.free_key(su), []).append(su)
    assert sorted(len(g) for g in groups.values()) == [1, 1, 2]
    for group in groups.values():
        st = rb.stack(group)
        X, ok = rb.solve_many(st, rb.loads_many(st, CASES))
        assert ok.all()
        for j, su in enumerate(group):
            for c, case in enumerate(CASES):
                if not case.is_zero:
                    x = X[j * len(CASES) + c]
                    assert _gap(x, rl.solve_x(su, rl.loads(su, case)), st.x0[j]) < GAP, case.name


def test_every_response_is_the_per_case_response(setups, batched):
    for su, got in zip(setups, batched):
        for case, r in zip(CASES, got):
            ref = rresp.respond(su, case)
            scale = max(float(np.linalg.norm(ref.deflection)), 1e-3)  # mm
            assert np.allclose(r.tip, ref.tip, rtol=0, atol=GAP * scale)
            assert np.allclose(r.deflection, ref.deflection, rtol=0, atol=GAP * scale)
            assert np.allclose(r.unloaded_tip, ref.unloaded_tip, rtol=0, atol=1e-12)
            assert np.allclose(r.rotation, ref.rotation, rtol=0, atol=1e-9)
            assert np.allclose(r.tau, ref.tau, rtol=1e-7, atol=1e-12)
            assert np.allclose(r.twist, ref.twist, rtol=1e-7, atol=1e-12)
            assert np.allclose(r.reaction, ref.reaction, rtol=1e-9, atol=1e-12)
            for a, b in zip(r.strain, ref.strain):
                assert np.allclose(a, b, rtol=1e-7, atol=1e-12)


def test_the_comparison_catches_a_linearised_answer(setups):
    """One chord step from the unloaded state (the linearised prediction, as a solver that judged
    convergence on its predicted residual would return) is far outside GAP: the tests above can fail."""
    st = rb.stack(setups[:1])
    lo = rb.loads_many(st, CASES[:1])
    J = rb.unloaded_jacobians(st, lo)[0]
    su, x0 = setups[0], st.x0[0]
    case_lo = rl.loads(su, CASES[0])
    one = x0 - np.linalg.solve(J, rl.residual(su, case_lo, x0[None])[0])
    assert _gap(one, rl.solve_x(su, case_lo), x0) > 1e3 * GAP


def test_a_case_the_chord_iteration_gives_up_is_solved_alone(setups, monkeypatch):
    """Items the chord iteration leaves (ok False) go to the per-case solver, with its answer."""
    real = rb.solve_many
    monkeypatch.setattr(rb, "solve_many", lambda st, lo: (real(st, lo)[0] * 0.0, np.zeros(lo.F.shape[0], bool)))
    got = rresp.respond_many(setups[:1], CASES[:2])[0]
    for case, r in zip(CASES, got):
        assert np.array_equal(r.x, rl.solve_x(setups[0], rl.loads(setups[0], case)))


def test_no_equilibrium_is_none(setups, monkeypatch):
    """An item neither the chord iteration nor the per-case solver settles is None, the others kept."""
    real_many, real_x = rb.solve_many, rl.solve_x

    def lost_above_1N(su, lo, **kw):
        if np.abs(lo.F).max() > 1.0:
            raise stx.EquilibriumLost(0.5, None)
        return real_x(su, lo, **kw)

    monkeypatch.setattr(rb, "solve_many", lambda st, lo: (real_many(st, lo)[0], np.zeros(lo.F.shape[0], bool)))
    monkeypatch.setattr(rl, "solve_x", lost_above_1N)
    big = ld.LoadCase(points=(ld.PointLoad(force=(2.0, 0.0, 0.0)),), name="big")
    got = rresp.respond_many(setups[:1], [CASES[0], big])[0]
    assert got[1] is None and got[0] is not None


def test_stacks_need_the_same_free_elements(setups):
    assert rb.free_key(setups[0]) != rb.free_key(setups[2])
    with pytest.raises(ValueError, match="free elements"):
        rb.stack([setups[0], setups[2]])


def _per_case(setups, cases):
    """The reference path: every case at every sample by robot_response.respond alone."""
    out = []
    for su in setups:
        row = []
        for case in cases:
            try:
                row.append(rresp.respond(su, case))
            except stx.EquilibriumLost:
                row.append(None)
        out.append(row)
    return out


def test_the_checks_are_the_per_case_checks(monkeypatch):
    """C801–C804 of a file with three cases at the robot's 16 samples: every status, ratio, limit and
    message equal to the checks fed by the per-case solve (ratios to 1e-7 relative: see GAP)."""
    data = template("sec5_two_segment_nitinol")
    data["loads"] = [{"name": "probe", "tip_force_N": [0.02, 0, 0]}, {"name": "side", "tip_force_N": [0, 0.05, 0]},
                     {"name": "push", "tip_force_N": [0, 0, -0.1], "at_mm": 100.0}]
    rr = resolve_robot(parse_robot(data))
    samples = rlc.samples_of(sample_joints(rr, 8192))
    assert len(samples) == 16
    fast = rlc.run(rr, samples)
    monkeypatch.setattr(rresp, "respond_many", _per_case)
    ref = rlc.run(rr, samples)
    assert [c.code for c in fast] == [c.code for c in ref] and len(fast) == 12
    for a, b in zip(fast, ref):
        assert (a.status, a.message, a.limit, dict(a.extra)) == (b.status, b.message, b.limit, dict(b.extra))
        assert a.value == pytest.approx(b.value, rel=1e-7, abs=1e-12)

"""The loaded statics of a multi-segment robot (model/robot_loads.py, model/loaded_inverse.py) and
``simulate --joints``/``ik`` under --load (app/robot_loads_cli.py), against the kinematics, the
linear robot compliance, closed forms of the straight robot and the single-pair solve."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from cppr_fab.app.cli import main
from cppr_fab.app.robot_file import load_robot
from cppr_fab.model import compliance as cp
from cppr_fab.model import kinematics as kin
from cppr_fab.model import loads as ld
from cppr_fab.model import response as rsp
from cppr_fab.model import robot_loads as rl
from cppr_fab.model import robot_response as rresp
from cppr_fab.model import robot_statics as rs
from cppr_fab.model import statics as stx
from cppr_fab.model.robot import resolve_robot
from tests.helpers import ROOT
from tests.test_robot_statics import _EI_sym, _in_plane_rotation_per_moment

SEC5 = str(ROOT / "templates" / "sec5_two_segment_nitinol.json")
T1 = str(ROOT / "templates" / "table1_nitinol.json")
NO_DENSITY = str(ROOT / "templates" / "design1_square_base_first.json")
SETS = [(0.0, [0.0, 0.0], [0.0, 0.0]), (2.0, [1.0, 1.0], [0.0, 1.0]), (5.0, [-1.0, 2.0], [0.3, -1.2])]


@pytest.fixture(scope="module")
def sec5():
    return resolve_robot(load_robot(ROOT / "templates" / "sec5_two_segment_nitinol.json"))


@pytest.fixture()
def joints(tmp_path):
    p = tmp_path / "j.json"
    p.write_text(json.dumps([{"z0_mm": 2.0, "segments": [{"q_mm": 1.0, "theta_deg": 0}, {"q_mm": 1.0, "theta_deg": 60}]}]))
    return str(p)


def _tip(F=(0.0, 0.0, 0.0), M=(0.0, 0.0, 0.0), s=None):
    return ld.LoadCase(points=(ld.PointLoad(force=tuple(F), moment=tuple(M), s=s),))


@pytest.mark.parametrize("z0,q,th", SETS)
def test_zero_load_is_the_kinematics(sec5, z0, q, th):
    """Zero load: the stacked frames of the chains reproduce kinematics.forward (a separate
    composition of eq 13's planar transforms) to 1e-12 relative, at every segment's tip."""
    su = rl.setup(sec5, z0, q, th)
    pose = kin.forward(sec5, kin.joints(z0, q, th))
    fr = rl.frames(su, rl.loads(su, ld.LoadCase()), rl.unloaded_x(su)[None])
    scale = np.abs(pose.tip_position[0]).max()
    for k in range(sec5.m):
        assert np.abs(fr.o_tip[k][0] - pose.tips[0, k, :3, 3]).max() <= 1e-12 * scale
        assert np.abs(fr.R_tip[k][0] - pose.tips[0, k, :3, :3]).max() <= 1e-12
    r = rresp.respond(su, ld.LoadCase())
    assert np.abs(r.tip - pose.tip_position[0]).max() <= 1e-12 * scale
    assert np.all(r.deflection == 0.0)


@pytest.mark.parametrize("z0,q,th", SETS[1:])
def test_small_loads_match_the_linear_robot_compliance(sec5, z0, q, th):
    """Central differences of the nonlinear solve at ±h against robot_statics.robot_compliance (the
    linearised serial-spring model, written separately): the difference is the O(h²) truncation,
    measured below 5e-9 of max|C| at h = 1e-4 N / 1e-3 N·mm; 1e-6 leaves room for the solver's
    1e-11 residual divided by h."""
    su = rl.setup(sec5, z0, q, th)
    C = rs.robot_compliance(sec5, z0, q, th)
    fd = np.zeros((6, 6))
    for c in range(6):
        h = 1e-4 if c < 3 else 1e-3
        w = np.zeros(6)
        w[c] = h
        p, m = (rresp.respond(su, _tip(sg * w[:3], sg * w[3:])) for sg in (1.0, -1.0))
        fd[:3, c] = (p.tip - m.tip) / (2 * h)
        fd[3:, c] = (p.rotation - m.rotation) / (2 * h)
    assert np.abs(fd - C).max() <= 1e-6 * np.abs(C).max()


def _coupling_check(sec5):
    """Straight robot, small tip moments on the distal pair (linear range): the rotation is pair 2's
    plus pair 1's through the transmission — closed forms of tests/test_robot_statics (every notch
    carries the tip moment; about x with E I_sym + the transmission's EI across the plane, about y
    the in-plane balance with the actuator holding q)."""
    s1, s2 = sec5.segments
    d1, d2 = s1.design, s2.design
    h1 = np.array([r.h for r in d1.notches.rows])
    h2 = np.array([r.h for r in d2.notches.rows])
    EI_t90 = sum(c.EI(np.pi / 2) for c in s1.couplings)[0]
    EI_t0 = sum(c.EI(0.0) for c in s1.couplings)[0]
    su = rl.setup(sec5, 0.0, [0.0, 0.0], [0.0, 0.0])
    M = 1e-3  # N·mm: rotations ~1e-6 rad, the linear range
    rx = rresp.respond(su, _tip(M=(M, 0.0, 0.0))).rotation[0] / M
    ry = rresp.respond(su, _tip(M=(0.0, M, 0.0))).rotation[1] / M
    expect_x = np.sum(h1 / (_EI_sym(d1) + EI_t90)) + np.sum(h2 / _EI_sym(d2))
    expect_y = _in_plane_rotation_per_moment(d1, EI_t0) + _in_plane_rotation_per_moment(d2, 0.0)
    assert rx == pytest.approx(expect_x, rel=1e-9)  # the out-of-plane part is linear: round-off only
    # measured 2e-14: at q = 0 the nonlinear terms of a 1e-3 N·mm moment are far below 1e-9; leaving
    # EI_t out moves it 1.1e-4, the transfer to pair 1 out 23 %
    assert ry == pytest.approx(expect_y, rel=1e-9)
    # bent robot, a small tip force: pair 1's own tip turns by its planar compliance (compliance.planar
    # of its chain alone) times the wrench carried by hand from the robot tip to pair 1's tip (the
    # kinematics' frames); first order: at 1e-4 N the O(F) relative remainder is 6e-6 (1e-3 N: 6e-5)
    z0, q, th = 0.0, [1.0, 1.0], [0.0, 1.0]
    su = rl.setup(sec5, z0, q, th)
    F = np.array([1e-4, 5e-5, 0.0])
    r = rresp.respond(su, _tip(F=F))
    pose = kin.forward(sec5, kin.joints(z0, q, th))
    R1, p1, tip = pose.bases[0, 0, :3, :3], pose.tips[0, 0, :3, 3], pose.tip_position[0]
    f, m = R1.T @ F, R1.T @ np.cross(tip - p1, F)
    st = stx.solve(su.chains[0], ld.LoadCase())
    expect = cp.planar(st) @ np.array([f[0], f[2], m[1]])
    got = np.array(r.states[0].tip) - np.array(st.tip)
    assert np.abs(got - expect).max() <= 1e-4 * np.abs(expect).max()


def test_a_tip_load_deflects_the_proximal_pair_through_the_transmission(sec5):
    _coupling_check(sec5)


def test_the_coupling_test_fails_without_the_transmission(sec5, monkeypatch):
    """The check above is not vacuous: with the load beyond pair 1 no longer carried to it (the
    transfer point's force and moment zeroed) it fails."""
    loads, moments = rl.loads, rl.moments

    def no_transfer_loads(su, case):
        lo = loads(su, case)
        lays = tuple(l if i == len(lo.lays) - 1 else ld.Layout(piece=l.piece, frac=l.frac, s=l.s,
                                                                  F=np.vstack([l.F[:-1], np.zeros(3)]), M=l.M)
                     for i, l in enumerate(lo.lays))
        return dataclasses.replace(lo, lays=lays)

    def no_transfer_moments(su, lo, fr):
        out = moments(su, lo, fr)
        for M in out[:-1]:
            M[:, -1] = 0.0
        return out

    monkeypatch.setattr(rl, "loads", no_transfer_loads)
    monkeypatch.setattr(rl, "moments", no_transfer_moments)
    with pytest.raises(AssertionError):
        _coupling_check(sec5)


def test_the_coupling_test_fails_without_the_transmission_stiffness(sec5, monkeypatch):
    """Nor with pair 1's notches missing the transmission tubes' EI_t (the uncoupled pairs)."""
    monkeypatch.setattr(rl, "pairs_at", lambda seg, i, theta, q=None: seg.pairs_free)
    with pytest.raises(AssertionError):
        _coupling_check(sec5)


def _rz(a):
    return np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])


def test_turning_load_and_robot_turns_the_answer(sec5):
    """Every θ_k + α and every load (and gravity) turned by Rz(α): the loaded tip, its deflection
    and the base reaction turn by Rz(α) (the coupling depends on relative turns only), 1e-9 mm; z₀
    translates it."""
    z0, q, th = 1.0, [1.0, 1.5], [0.2, 1.1]
    F, M, g = np.array([0.02, -0.01, 0.005]), np.array([0.3, 0.1, -0.2]), np.array([3.0, -2.0, -9.0])
    Fs = np.array([0.0, 0.01, 0.0])

    def case(R):
        return ld.LoadCase(points=(ld.PointLoad(force=tuple(R @ F), moment=tuple(R @ M)),
                                   ld.PointLoad(force=tuple(R @ Fs), s=60.0)), gravity=tuple(R @ g))

    a = 0.7
    R = _rz(a)
    r0 = rresp.respond(rl.setup(sec5, z0, q, th), case(np.eye(3)))
    ra = rresp.respond(rl.setup(sec5, z0, q, np.array(th) + a), case(R))
    assert np.abs(ra.tip - R @ r0.tip).max() <= 1e-9
    assert np.abs(ra.deflection - R @ r0.deflection).max() <= 1e-9
    assert np.abs(ra.direction - R @ r0.direction).max() <= 1e-12
    assert np.abs(ra.reaction[:3] - R @ r0.reaction[:3]).max() <= 1e-12
    assert np.abs(ra.reaction[3:] - R @ r0.reaction[3:]).max() <= 1e-9
    assert np.abs(ra.twist - r0.twist).max() <= 1e-12
    # z0 shifts the whole robot along the base axis: the same deflection, the tip moved by Δz0
    rz = rresp.respond(rl.setup(sec5, z0 + 5.0, q, th), case(np.eye(3)))
    assert np.abs(rz.tip - r0.tip - np.array([0.0, 0.0, 5.0])).max() <= 1e-9
    assert np.abs(rz.deflection - r0.deflection).max() <= 1e-9


@pytest.mark.parametrize("q", [0.0, 1.5, -1.0])
def test_one_segment_robot_is_the_single_pair_solve(q):
    """A one-segment robot file: the robot solve equals response.respond of the pair (the same
    chain, the same loads, identity frames). The two are solved by different root finders (Newton
    here, hybr there), each to a scaled residual ≤ 1e-11 and in practice far below (Newton's last
    step is quadratic): they agree to 1e-12 relative (measured: 2e-14 in the direction)."""
    rr = resolve_robot(load_robot(ROOT / "templates" / "table1_nitinol.json"))
    d = rr.segments[0].design
    case = ld.LoadCase(points=(ld.PointLoad(force=(0.1, 0.05, -0.02), moment=(0.3, 0.2, 0.1)),
                               ld.PointLoad(force=(0.0, 0.1, 0.0), s=30.0)), gravity=(1.0, 2.0, -9.81))
    r = rresp.respond(rl.setup(rr, 0.0, [q], [0.0]), case)
    one = rsp.respond(d, stx.chain(d, q), case)
    assert np.abs(r.tip - one.tip).max() <= 1e-12 * np.abs(one.tip).max()
    assert np.abs(r.direction - one.direction).max() <= 1e-12
    assert r.tau[0] == pytest.approx(one.tau, rel=1e-12, abs=1e-12)
    assert np.abs(r.strain[0] - one.strain).max() <= 1e-12 * one.strain.max()
    assert r.twist[0] == pytest.approx(one.twist.sum(), rel=1e-12, abs=1e-16)
    assert np.abs(r.reaction - one.reaction).max() <= 1e-12 * np.abs(one.reaction).max()
    assert np.abs(r.rotation - one.rotation).max() <= 1e-12 * np.abs(one.rotation).max()


def _failing_beyond(share, F0):
    """A stand-in for the root finder that finds no state beyond ``share`` of a tip force F0 (N)
    (the model's rod always has one: this exercises the continuation and its report)."""
    root = rl._root

    def fake(su, lo, x0, tol):
        if np.abs(lo.F).max() > share * F0:
            return x0, False
        return root(su, lo, x0, tol)

    return fake


def test_equilibrium_lost_is_a_result(sec5, monkeypatch, capsys, joints):
    """No static state beyond 40 % of the load: the continuation stops below it and says how far it
    got; the command exits 1 naming equilibrium (never a traceback)."""
    monkeypatch.setattr(rl, "_root", _failing_beyond(0.4, 0.1))
    su = rl.setup(sec5, 0.0, [1.0, 1.0], [0.0, 0.0])
    with pytest.raises(stx.EquilibriumLost) as e:
        rresp.respond(su, _tip(F=(0.1, 0.0, 0.0)))
    assert 0.25 <= e.value.fraction <= 0.4
    assert main(["simulate", SEC5, "--joints", joints, "--load", "tip:0.1,0,0", "--json"]) == 1
    assert "no static state beyond" in capsys.readouterr().err


# --------------------------------------------------------------------------- the commands


def test_simulate_joints_under_load_json(capsys, sec5, joints):
    assert main(["simulate", SEC5, "--joints", joints, "--load", "tip:0.02,0,0", "--gravity", "0,0,-9.81",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    r = out["results"][0]
    assert out["frame"] == "base" and len(r["segments"]) == 2
    case = ld.LoadCase(points=(ld.PointLoad(force=(0.02, 0.0, 0.0)),), gravity=(0.0, 0.0, -9.81))
    ref = rresp.respond(rl.setup(sec5, 2.0, [1.0, 1.0], [0.0, np.radians(60)]), case)
    assert np.allclose(r["tip_mm"], ref.tip, rtol=0, atol=1e-12)
    pose = kin.forward(sec5, kin.joints(2.0, [1.0, 1.0], [0.0, np.radians(60)]))
    assert np.allclose(r["unloaded_tip_mm"], pose.tip_position[0], rtol=0, atol=1e-10)
    # the base reaction balances the loads: the tip force and both segments' weight
    assert r["base_reaction"]["force_N"][0] == pytest.approx(-0.02, abs=1e-15)
    assert r["base_reaction"]["force_N"][2] > 0


def test_simulate_joints_past_the_capacity_exit_1(capsys, joints):
    assert main(["simulate", SEC5, "--joints", joints, "--load", "tip:50,0,0"]) == 1
    assert "strain_max" in capsys.readouterr().err


@pytest.mark.parametrize("argv,words", [
    (["--load", "tip:nan,0,0"], "--load"),
    (["--load", "at:400:0.1,0,0"], "outside the robot"),
    (["--load", "tip:1,2"], "--load"),
    (["--gravity", "0,0,inf"], "--gravity"),
    (["--load", "tip:0.1,0,0", "--elements", "0"], "--elements"),
])
def test_bad_robot_load_options_exit_2(capsys, joints, argv, words):
    assert main(["simulate", SEC5, "--joints", joints] + argv) == 2
    assert words in capsys.readouterr().err


def test_robot_gravity_without_density_exit_2(capsys, tmp_path):
    p = tmp_path / "j1.json"
    p.write_text(json.dumps([{"segments": [{"q_mm": 0.5}]}]))
    assert main(["simulate", NO_DENSITY, "--joints", str(p), "--gravity", "0,0,-9.81"]) == 2
    assert "density_g_cm3" in capsys.readouterr().err


def test_ik_under_load_hits_the_target_when_resimulated(capsys, sec5):
    """ik --load: its joints, simulated again with the load (an independent call of the loaded solve
    at the printed joints), put the tip on the target within the tolerance."""
    pose = kin.forward(sec5, kin.joints(5.0, [1.0, 2.0], [0.3, 1.0]))
    target = pose.tip_position[0]
    tol = 1e-6
    assert main(["ik", SEC5, "--tip", ",".join(f"{v:.12g}" for v in target), "--load", "tip:0.02,-0.01,0",
                 "--tol", str(tol), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    j = out["joints"]
    q = [s["q_mm"] for s in j["segments"]]
    th = [np.radians(s["theta_deg"]) for s in j["segments"]]
    r = rresp.respond(rl.setup(sec5, j["z0_mm"], q, th), _tip(F=(0.02, -0.01, 0.0)))
    target = np.array([float(f"{v:.12g}") for v in target])
    assert np.linalg.norm(r.tip - target) <= tol
    assert np.linalg.norm(r.deflection) > 100 * tol  # the load matters: the unloaded answer would miss


def test_gravity_base_reaction_is_the_robots_weight(sec5):
    """Gravity on a bent robot: the base carries the weight of every tube (ρ × volume, from the
    uncut annulus and each notch's kept area, computed here from the sections), whatever the q."""
    from cppr_fab.model.sections import notch_section

    W = 0.0
    for s in sec5.segments:
        d = s.design
        h = np.array([r.h for r in d.notches.rows])
        for tube, gs in ((d.outer, [r.g_outer for r in d.notches.rows]), (d.inner, [r.g_inner for r in d.notches.rows])):
            r1, r2 = tube.od / 2, tube.od / 2 - tube.wall
            A = np.pi * (r1 * r1 - r2 * r2)
            V = A * (d.outer_length - h.sum()) + np.sum(notch_section(tube.section, d.cut, np.array(gs)).area * h)
            W += tube.material.density * 1e-6 * V * 9.81  # g/cm³ → kg/mm³; N
    su = rl.setup(sec5, 0.0, [1.5, -1.0], [0.0, 0.8])
    r = rresp.respond(su, ld.LoadCase(gravity=(0.0, 0.0, -9.81)))
    assert r.reaction[2] == pytest.approx(W, rel=1e-12)
    assert np.abs(r.reaction[:2]).max() == 0.0


def test_simulate_joints_under_load_in_the_notch1_frame(capsys, sec5, joints):
    argv = ["simulate", SEC5, "--joints", joints, "--load", "tip:0.02,0,0", "--json"]
    assert main(argv) == 0
    base = json.loads(capsys.readouterr().out)["results"][0]
    assert main(argv + ["--frame", "notch1"]) == 0
    n1 = json.loads(capsys.readouterr().out)["results"][0]
    b1 = sec5.segments[0].design.base_length
    assert n1["tip_mm"][2] == pytest.approx(base["tip_mm"][2] - b1, abs=1e-12)
    assert n1["deflection_mm"] == base["deflection_mm"]
    F = np.array(base["base_reaction"]["force_N"])
    M = np.array(base["base_reaction"]["moment_Nmm"]) - np.cross([0.0, 0.0, b1], F)
    assert np.allclose(n1["base_reaction"]["moment_Nmm"], M, rtol=0, atol=1e-12)

"""Inverse kinematics: the reach tolerance, bounded targets and the nearest reachable point.

The references: forward kinematics (a target made from joints is reachable; a reported point is
where its joints put the tip), the robot's centreline length (no tip is farther from its base
point than the arc from the base, eq 10), and a dense workspace scan written here on its own — tip
samples over a grid of the joints, each sample's distance to the target minimised in closed form
over the free turn about the base axis and the base translation z₀ (the robot is symmetric under
both) — against which the reported nearest point must be as near, within the scan's sampling bound.
"""

from __future__ import annotations

import json
from itertools import product

import numpy as np
import pytest

from cppr_fab.app.cli import main
from cppr_fab.app.robot_file import load_robot
from cppr_fab.model import inverse as ik
from cppr_fab.model import kinematics as kin
from cppr_fab.model.robot import resolve_robot
from helpers import ROOT

TABLE1 = ROOT / "templates" / "table1_nitinol.json"
SEC5 = ROOT / "templates" / "sec5_two_segment_nitinol.json"


@pytest.fixture(scope="module")
def table1():
    return resolve_robot(load_robot(TABLE1))


@pytest.fixture(scope="module")
def sec5():
    return resolve_robot(load_robot(SEC5))


def _run(capsys, *args, code):
    assert main(["ik", *map(str, args)]) == code
    return capsys.readouterr()


# --------------------------------------------------------------------------- tolerance


def test_the_issues_target_is_reached_within_the_default_tolerance(capsys):
    """Table I's tip at q = 2.95 as a table prints it (4 decimals): 3.5e-5 mm off the reachable curve."""
    out = _run(capsys, TABLE1, "--tip", "13.2661,0,60.9053", code=0).out
    assert "residual = 3.4" in out and "tolerance 0.001 mm" in out
    data = json.loads(_run(capsys, TABLE1, "--tip", "13.2661,0,60.9053", "--json", code=0).out)
    assert data["reachable"] and data["tolerance_mm"] == ik.TOL_MM == 1e-3
    assert 1e-5 < data["residual_mm"] < 1e-4  # rounding to 4 decimals leaves at most 5e-5 per coordinate
    # a tolerance below that residual: out of reach, the residual and nearest point still reported
    got = _run(capsys, TABLE1, "--tip", "13.2661,0,60.9053", "--tol", "1e-6", "--json", code=1)
    data = json.loads(got.out)
    assert not data["reachable"] and data["tolerance_mm"] == 1e-6 and 1e-5 < data["residual_mm"] < 1e-4
    assert "nearest reachable point" in got.err and "away" in got.err


@pytest.mark.parametrize("tol", ["0", "-1", "2", "nan", "inf", "1e-10"])
def test_a_tolerance_outside_its_bounds_exits_2_naming_it(tol, capsys):
    err = _run(capsys, TABLE1, "--tip", "1,0,60", f"--tol={tol}", code=2).err
    assert "--tol" in err and "[1e-09, 1] mm" in err and "Traceback" not in err


def test_solve_refuses_a_bad_tolerance_or_target(table1):
    with pytest.raises(ValueError, match="tol"):
        ik.solve(table1, [0.0, 0.0, 60.0], tol=0.0)
    with pytest.raises(ValueError, match="target"):
        ik.solve(table1, [0.0, 0.0, 2e6])
    with pytest.raises(ValueError, match="direction"):
        ik.solve(table1, [0.0, 0.0, 60.0], direction=[0.0, 0.0, 0.0])


# --------------------------------------------------------------------------- target bounds (#19 item 7)


@pytest.mark.parametrize("tip", ["1e300,0,0", "0,0,-1e300", "1000001,0,0", "inf,0,0", "nan,0,0", "1e400,0,0"])
@pytest.mark.parametrize("as_json", [False, True])
def test_a_tip_beyond_the_bound_exits_2_naming_tip(tip, as_json, capsys):
    got = _run(capsys, TABLE1, f"--tip={tip}", *(["--json"] if as_json else []), code=2)
    assert "--tip" in got.err and "1e+06" in got.err
    assert got.out == "" and "Traceback" not in got.err and len(got.err.splitlines()) <= 3  # no warnings


@pytest.mark.parametrize("direction,needle", [("0,0,1e300", "within ±1e+06"), ("0,0,0", "zero vector"),
                                              ("1e-12,0,0", "zero vector"), ("nan,0,1", "finite"),
                                              ("0,1", "three")])
def test_a_bad_direction_exits_2_naming_it(direction, needle, capsys):
    err = _run(capsys, TABLE1, "--tip", "0,0,64", f"--direction={direction}", "--json", code=2).err
    assert "--direction" in err and needle in err and "Traceback" not in err


def test_a_direction_is_normalised(capsys):
    a = json.loads(_run(capsys, TABLE1, "--tip", "0,0,64.71", "--direction", "0,0,5", "--json", code=0).out)
    b = json.loads(_run(capsys, TABLE1, "--tip", "0,0,64.71", "--direction", "0,0,1", "--json", code=0).out)
    assert a["target_direction"] == [0.0, 0.0, 1.0] and a["joints"] == b["joints"]
    assert ik.unit([3e5, 4e5, 0.0]) == pytest.approx([0.6, 0.8, 0.0], abs=1e-15)  # no overflow in the length


@pytest.mark.parametrize("tip", ["1e6,0,0", "0,0,-1e6", "1e6,1e6,1e6", "0,0,400"])
def test_a_tip_beyond_the_robots_length_is_unreachable_at_once(tip, sec5, capsys):
    got = _run(capsys, SEC5, f"--tip={tip}", "--json", code=1)
    data = json.loads(got.out)
    assert data["beyond_reach"] and not data["reachable"] and data["nearest_reachable_mm"] == data["tip_mm"]
    assert "beyond the robot's reach" in got.err and "nearest reachable point" in got.err
    target = np.array([float(v) for v in tip.split(",")])
    assert data["residual_mm"] == pytest.approx(np.linalg.norm(np.array(data["tip_mm"]) - target), rel=1e-12)
    # decided at once, the nearest point within the same budget as any target
    sol = ik.solve(sec5, target)
    assert sol.beyond_reach and sol.evaluations <= ik.MAX_EVALS
    back = kin.forward(sec5, kin.joints(sol.z0, sol.q, sol.theta)).tip_position[0]
    assert back == pytest.approx(sol.tip, abs=1e-9)


# --------------------------------------------------------------------------- reach and the nearest point


def _random_joints(rr, m, seed):
    rng = np.random.default_rng(seed)
    q = np.stack([rng.uniform(*s.q_range, m) for s in rr.segments], axis=1)
    z0 = rng.uniform(*rr.robot.z0_range, m) if rr.robot.z0_range else np.zeros(m)
    return kin.joints(z0, q, rng.uniform(-np.pi, np.pi, (m, rr.m)))


@pytest.mark.parametrize("name", ["table1", "sec5"])
def test_reach_bounds_every_tip(name, request):
    """No pose puts the tip farther from its base point (0, 0, z₀) than the atlas's reach."""
    rr = request.getfixturevalue(name)
    j = _random_joints(rr, 4000, 1)
    pose = kin.forward(rr, j)
    dist = np.linalg.norm(pose.tip_position - np.column_stack([0 * j.z0, 0 * j.z0, j.z0]), axis=1)
    reach = ik.atlas_of(rr).reach_mm
    assert dist.max() <= reach
    assert reach <= 1.02 * pose.arc[:, -1].max()  # and it is the centreline length, not a loose bound


def _scan(rr, nq, nturn):
    """Dense scan: tips over a grid of (q_k, θ_k − θ_{k−1}) at θ₁ = 0, z₀ = 0, and the grid's shape."""
    K = rr.m
    qs = [np.linspace(*s.q_range, nq) for s in rr.segments]
    rel = np.linspace(-np.pi, np.pi, nturn, endpoint=False)
    axes = [qs[0]] + [a for k in range(1, K) for a in (qs[k], rel)]
    G = np.array(list(product(*axes)))
    q = np.column_stack([G[:, 0]] + [G[:, 2 * k - 1] for k in range(1, K)])
    theta = np.column_stack([np.zeros(len(G))] + [G[:, 2 * k] for k in range(1, K)]).cumsum(axis=1)
    return kin.forward(rr, kin.joints(0.0, q, theta)).tip_position, [len(a) for a in axes]


def _nearest(rr, scan, target):
    """The scan's least distance to ``target``, each sample's minimised in closed form over the
    common turn and z₀, and the scan's sampling bound: the largest change of that distance between
    grid neighbours (the distance at any pose lies within it of some sample's)."""
    tip, shape = scan
    lo, hi = rr.robot.z0_range or (0.0, 0.0)
    dz = target[2] - tip[:, 2]
    d = np.hypot(np.hypot(tip[:, 0], tip[:, 1]) - np.hypot(target[0], target[1]), dz - np.clip(dz, lo, hi))
    grid = d.reshape(shape)
    step = max(float(np.max(np.abs(np.diff(grid, axis=a)))) for a in range(grid.ndim))
    for a in range(2, grid.ndim, 2):  # the turns wrap
        step = max(step, float(np.max(np.abs(np.take(grid, 0, a) - np.take(grid, -1, a)))))
    return float(d.min()), step


@pytest.mark.parametrize("name,nq,nturn,seed", [("table1", 4001, 1, 3), ("sec5", 33, 64, 4)])
def test_the_nearest_point_of_an_unreachable_target_is_nearest(name, nq, nturn, seed, request):
    rr = request.getfixturevalue(name)
    rng = np.random.default_rng(seed)
    tips = kin.forward(rr, _random_joints(rr, 6, seed)).tip_position
    # off the workspace: pushed out (far, and just beyond: many basins of nearly equal distance),
    # pulled toward the base, or thrown sideways
    targets = np.concatenate([tips * [[1.3, 1.3, 1.15]], tips * [[1.04, 1.04, 1.02]], tips * [[0.4, 0.4, 0.5]],
                              tips + rng.normal(size=(6, 3)) * 25])
    checked, scan = 0, _scan(rr, nq, nturn)
    for t in targets:
        sol = ik.solve(rr, t)
        if sol.reachable:
            continue
        checked += 1
        assert sol.evaluations <= ik.MAX_EVALS
        back = kin.forward(rr, kin.joints(sol.z0, sol.q, sol.theta)).tip_position[0]
        assert back == pytest.approx(sol.tip, abs=1e-9)  # a real pose
        best, bound = _nearest(rr, scan, t)
        # never farther than the scan's nearest sample, up to what the evaluation budget leaves
        # (ik.NEAREST_MM or NEAREST_SHARE of the distance; the bench prints the gap to unbounded
        # solves), and no nearer than the true nearest point can be: the sampling bound below the best
        assert sol.residual_mm <= best + max(ik.NEAREST_MM, ik.NEAREST_SHARE * best)
        assert sol.residual_mm >= best - bound
    assert checked >= 8


def test_reachable_targets_are_reached_to_round_off(sec5):
    j = _random_joints(sec5, 30, 12)
    for t in kin.forward(sec5, j).tip_position:
        sol = ik.solve(sec5, t)
        assert sol.reachable and sol.residual_mm <= 1e-6 and sol.evaluations <= ik.MAX_NFEV


def test_the_atlas_is_built_once_per_robot(sec5):
    assert ik.atlas_of(sec5) is ik.atlas_of(sec5)
    at = ik.atlas_of(sec5)
    assert at.q.shape[0] == int(np.prod(at.shape)) and at.rel[:, 0].max() == 0.0

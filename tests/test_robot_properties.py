"""Properties of a robot that a planted-bug run showed untested (issue 19): the eq-10 centreline
length in the frame composition, the transmission's cover at the push extreme, the workspace
volume's unit, and IK's direction error.

Each is checked against a computation written here: eq 10 summed by hand, the cut positions of the
sliding inner tube, a solid of revolution whose volume is π R² Z, and the angle between two unit
vectors from their dot product.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from cppr_fab.app.design_file import parse_design
from cppr_fab.app.robot_build import robot_report
from cppr_fab.app.robot_file import parse_robot
from cppr_fab.model import inverse as ik
from cppr_fab.model import kinematics as kin
from cppr_fab.model import mechanics as mech
from cppr_fab.model import robot as rb
from cppr_fab.model import workspace as ws

from helpers import template
from test_robot import SEG1


@pytest.fixture(scope="module")
def sec5_robot():
    return parse_robot(template("sec5_two_segment_nitinol"))


@pytest.fixture(scope="module")
def two(sec5_robot):
    return rb.resolve_robot(sec5_robot)


def _one_segment(q_range=None, z0_range=None):
    rr = rb.resolve_robot(rb.robot_of(parse_design(SEG1)))
    seg = rr.segments[0] if q_range is None else dataclasses.replace(rr.segments[0], q_range=q_range)
    return dataclasses.replace(rr, robot=dataclasses.replace(rr.robot, z0_range=z0_range), segments=(seg,))


def _eq10_arc(seg: rb.ResolvedSegment, kappa: np.ndarray) -> np.ndarray:
    """S = b + Σ_j h_j / (1 − γ_o,j κ_j) + n c + tip_length (eq 10), mm, for curvatures (m, n)."""
    d = seg.design
    h = np.array([r.h for r in d.notches.rows])
    gamma_o = seg.pairs.gamma_o
    return d.base_length + np.sum(h / (1.0 - gamma_o * kappa), axis=1) + len(h) * d.notches.c + d.tip_length


# --------------------------------------------------------------------------- eq 10 in the frames


def test_frames_use_the_earlier_segments_eq10_centreline_length(two):
    """With q₁ ≠ 0 segment 1's centreline length S₁ differs from its tubes' straight length (eq 10:
    l_j < h_j pulling, > h_j pushing), and the straight run of segment 2 before its first notch,
    b₂ − S₁(q₁), changes by as much."""
    s1, s2 = two.segments
    rng = np.random.default_rng(19)
    q1 = np.array([s1.q_range[0], 0.5 * s1.q_range[0], 0.5 * s1.q_range[1], s1.q_range[1]])
    q = np.stack([q1, rng.uniform(*s2.q_range, q1.size)], axis=1)
    q[0, 1] = 0.0  # one set with segment 2 straight as well
    th = rng.uniform(-np.pi, np.pi, q.shape)
    pose = kin.forward(two, kin.joints(0.0, q, th))
    S1 = _eq10_arc(s1, pose.states[0].kappa)
    straight = s1.design.base_length + sum(r.h for r in s1.design.notches.rows) + \
        s1.design.notches.n * s1.design.notches.c + s1.design.tip_length
    assert np.all(np.abs(S1 - straight) > 0.05)  # the property is visible: eq 10 adds ≥ 0.05 mm here
    assert np.allclose(pose.arc[:, 0], S1, rtol=0, atol=1e-9)
    # the tip from segment 1's tip frame: turn by Δθ₂, run b₂ − S₁ straight, then pair 2's planar shape
    p2 = s2.pairs
    sh = mech.shape(p2, mech.solve_q(p2, q[:, 1]), s2.design.tip_length)
    local = np.stack([sh.x[:, -1], np.zeros(q.shape[0]), sh.z[:, -1] + s2.design.base_length - S1], axis=1)
    R = kin.rot_z(th[:, 1] - th[:, 0])[:, :3, :3]
    F1 = pose.tips[:, 0]
    expect = F1[:, :3, 3] + np.einsum("mij,mjk,mk->mi", F1[:, :3, :3], R, local)
    # τ is solved to ~1e-11 mm of q; the frames compose in double precision: 1e-9 mm
    assert np.allclose(pose.tip_position, expect, rtol=0, atol=1e-9)


# --------------------------------------------------------------------------- transmission cover


def test_transmission_covers_the_bend_at_the_push_extreme_when_the_push_exceeds_the_pull(sec5_robot):
    """Segment 2's inner tube slides by −q₂ against its outer tube: at the push extreme q_min < 0
    its cuts sit |q_min| further from the base. With |q_min| > q_max + 1 mm a margin taken from the
    pull alone would leave segment 1's first notch uncut on that tube."""
    segs = list(sec5_robot.segments)
    d2 = segs[1].design
    segs[1] = dataclasses.replace(segs[1], design=dataclasses.replace(
        d2, actuation=dataclasses.replace(d2.actuation, q_max=0.5)))
    rr = rb.resolve_robot(dataclasses.replace(sec5_robot, segments=tuple(segs)))
    s1, s2 = rr.segments
    q_min, q_max = s2.q_range
    assert q_max == 0.5 and -q_min > q_max + 1.0  # the case the property is about
    pat = s2.pattern
    bases = pat.z_bases()
    for q in (q_min, 0.0, q_max):
        for slide in (0.0, -q):  # outer tube (fixed), inner tube (moved by −q)
            first, last = bases[0] + slide, bases[-1] + pat.h + slide
            assert first <= s1.bend_start, (q, slide)
            assert last >= s1.bend_end, (q, slide)


# --------------------------------------------------------------------------- workspace volume


def test_workspace_volume_in_the_report_is_in_cubic_mm():
    """One segment pulled over q ∈ [0, q_max] (tip x monotone from 0 to R), turned over 360° and
    translated over z₀ ∈ [0, Z]: the tips fill a solid of revolution whose every radius r ≤ R holds
    a z interval of length exactly Z, so its volume is ∫ 2π r Z dr = π R² Z."""
    Z = 30.0
    base = _one_segment()
    q_max = base.segments[0].q_range[1]
    rr = _one_segment(q_range=(0.0, q_max), z0_range=(0.0, Z))
    seg = rr.segments[0]
    qs = np.linspace(0.0, q_max, 201)
    sh = mech.shape(seg.pairs, mech.solve_q(seg.pairs, qs), seg.design.tip_length)
    x, z = sh.x[:, -1], sh.z[:, -1]
    assert np.all(np.diff(x) > 0)  # the precondition of the closed form
    R = float(x[-1])
    V = math.pi * R**2 * Z
    w = ws.workspace(rr, samples=100_000)
    rep = json.loads(json.dumps(robot_report(rr, w.to_dict(), [])))
    vol = rep["workspace"]["volume_mm3"]
    vox = vol["voxel_mm"]
    assert vox > 1.5  # a voxel far from 1 mm, so mm² (a factor vox) or a missing cube would show
    # ~5 samples per voxel leave few interior voxels empty; the cubes crossing the surface add at most
    # its area × a voxel (≈ 1.4e4 mm² × 1.75 mm ≈ 20 %), and fewer as a thin overlap is rarely hit
    # (1.2 % here). A mm² or cm³ slip is off by a factor 1.75 or 1000.
    assert 0.97 <= vol["voxel"] / V <= 1.2, (vol["voxel"], V)
    # the convex hull holds the solid and lies inside the cylinder r ≤ R over its z span
    cylinder = math.pi * R**2 * (float(z.max()) - float(z.min()) + Z)
    assert 0.99 * V <= vol["convex_hull"] <= cylinder


# --------------------------------------------------------------------------- IK direction error


@pytest.mark.parametrize("direction", [(0.0, 0.0, -1.0), (0.3, -0.1, -1.0)])
def test_ik_direction_error_is_the_angle_between_the_directions(direction):
    """For a direction the robot cannot take, the reported error is arccos(returned · requested)."""
    rr = _one_segment()
    seg = rr.segments[0]
    q = 0.5 * seg.q_range[1]
    target = kin.forward(rr, kin.joints(0.0, [q], [0.0])).tip_position[0]
    want = np.asarray(direction) / np.linalg.norm(direction)
    sol = ik.solve(rr, target, direction=direction)
    back = kin.forward(rr, kin.joints(sol.z0, sol.q, sol.theta)).tip_direction[0]
    angle = math.acos(float(np.clip(back @ want, -1.0, 1.0)))
    # the tip cone of this segment is under 60°, so both requests are more than 1 rad away
    assert angle > 1.0
    assert not sol.reachable
    # arccos is well conditioned far from 0 and π; the joints are re-evaluated exactly: 1e-9 rad
    assert sol.direction_error_rad == pytest.approx(angle, abs=1e-9)
    assert np.allclose(sol.direction, back, rtol=0, atol=1e-12)

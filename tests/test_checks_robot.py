"""The 7xx checks (across the segments of a robot): each rule with a passing and a failing case."""

from __future__ import annotations

import dataclasses
import math

import pytest

from cppr_fab.app.robot_file import parse_robot
from cppr_fab.checks.robot import cross_checks
from cppr_fab.model import transmission as tx
from cppr_fab.model.robot import resolve_robot
from cppr_fab.model.values import Tube, TubeSection

from helpers import template


@pytest.fixture(scope="module")
def sec5():
    return resolve_robot(parse_robot(template("sec5_two_segment_nitinol")))


def _status(rr, code):
    return {c.status for c in cross_checks(rr) if c.code == code}


def _with_segment(rr, k, **design_changes):
    s = rr.segments[k]
    d = dataclasses.replace(s.design, **design_changes)
    seg = dataclasses.replace(s, resolved=dataclasses.replace(s.resolved, design=d))
    segs = list(rr.segments)
    segs[k] = seg
    return dataclasses.replace(rr, segments=tuple(segs))


def test_nested_fit_pass_and_fail(sec5):
    assert _status(sec5, "C701") == {"pass"}
    big = Tube(TubeSection("circle", 3.3, 0.1), sec5.segments[1].design.outer.material)
    assert _status(_with_segment(sec5, 1, outer=big), "C701") == {"fail"}


def test_lumen_pass_and_fail(sec5):
    assert _status(sec5, "C702") == {"pass"}
    tight = dataclasses.replace(sec5, robot=dataclasses.replace(sec5.robot, lumen_min=1.9))
    assert _status(tight, "C702") == {"fail"}


def test_notch_overlap_pass_and_fail(sec5):
    assert _status(sec5, "C703") == {"pass"}
    assert _status(_with_segment(sec5, 1, base_length=100.0), "C703") == {"fail"}  # inside segment 1's bend


def test_notch_overlap_counts_the_tip_length(sec5):
    """Segment 2's first notch past segment 1's last rigid section but before its tip (the end of
    its outer tube, tip_length further) still shares that tube's stretch: a fail."""
    a = sec5.segments[0]
    bend_end = a.design.base_length + sum(r.h for r in a.design.notches.rows) + a.design.notches.n * a.design.notches.c
    tip = bend_end + a.design.tip_length
    assert a.design.tip_length > 0.5
    for b in (bend_end + 0.25, 0.5 * (bend_end + tip), tip - 0.25):
        assert _status(_with_segment(sec5, 1, base_length=b), "C703") == {"fail"}, b
    assert _status(_with_segment(sec5, 1, base_length=tip + 0.25), "C703") == {"pass"}


def test_transmission_cover_pass_and_fail(sec5):
    assert _status(sec5, "C704") == {"pass"}
    s = sec5.segments[1]
    short = dataclasses.replace(s, pattern=dataclasses.replace(s.pattern, n=s.pattern.n // 2))
    assert _status(dataclasses.replace(sec5, segments=(sec5.segments[0], short)), "C704") == {"fail"}


def test_transmission_strain_pass_and_fail(sec5):
    assert _status(sec5, "C705") == {"pass"}
    m = dataclasses.replace(sec5.segments[1].design.outer.material, strain_max=0.015)
    weak = Tube(sec5.segments[1].design.outer.section, m)
    assert "fail" in _status(_with_segment(sec5, 1, outer=weak), "C705")


def test_transmission_buckling_pass_and_fail(sec5):
    assert _status(sec5, "C706") == {"pass"}
    s = sec5.segments[1]
    tube = s.design.outer
    I_min = min(float(v) for v in tx.symmetric_moments(tube, "radial", s.pattern.g_outer))
    tau = max(float(s.resolved.tau), 1e-3)
    h = 1.2 * math.pi * math.sqrt(tube.E * I_min / tau)  # 20 % beyond Euler's critical length
    long = dataclasses.replace(s, pattern=dataclasses.replace(s.pattern, h=h))
    assert "fail" in _status(dataclasses.replace(sec5, segments=(sec5.segments[0], long)), "C706")



"""Printed two-segment robots of square and hexagonal tubes: the built meshes' transmission slices
against the polygon pair model (C610), and the whole build with its checks."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from cppr_fab.app.cli import main
from cppr_fab.app.robot_build import with_transmission
from cppr_fab.app.robot_file import parse_robot
from cppr_fab.fabrication.meshes import build_meshes, tube_mesh
from cppr_fab.fabrication.verify import slice_second_moments, transmission_planes, verify_tube
from cppr_fab.model import transmission_polygons as tp
from cppr_fab.model.robot import resolve_robot

from helpers import printed_robot

SHAPES = ["square", "hexagon"]


@pytest.fixture(scope="module", params=SHAPES)
def seg2(request):
    rr = with_transmission(resolve_robot(parse_robot(printed_robot(request.param))))
    s = rr.segments[1]
    return s, build_meshes(s.resolved.design)


def test_the_mesh_slices_are_the_polygon_pair_sections(seg2):
    """Every transmission pair is sliced three times; the slices' area and second moments match the
    pair section clipped at the pair's own angle to 1e-9 relative (the outlines are exact polygons,
    so only the booleans' float64 rounding, ~1e-12 of the part, remains). The hexagon's 0° and 90°
    pairs differ by more than 1 % in area, so a model of 'the 0° section turned' would fail here."""
    s, m = seg2
    d, pat = s.resolved.design, s.pattern
    sec = d.outer.section
    for which in ("outer", "inner"):
        v = verify_tube(d, which, getattr(m, which))
        assert v.holds, v.problems
        zs, k, a = transmission_planes(d, which)
        assert v.transmission["planes"] == len(zs) == 3 * pat.n
        w = v.transmission["worst"]
        assert 0 <= w["deviation"] <= w["bound"]
    zs, k, a = transmission_planes(d, "outer")
    area, _, _, xx, yy, xy = slice_second_moments(m.outer, zs)
    for ang in (0.0, math.pi / 2):
        ps = tp.pair_section(sec, pat.g_outer, ang)
        J = ps.design_frame()
        sel = np.isclose(np.mod(a, np.pi), ang)
        assert sel.any()
        assert np.abs(area[sel] - ps.area).max() <= 1e-9 * ps.area
        assert np.abs(xx[sel] - J[0, 0]).max() <= 1e-9 * J.max() and np.abs(yy[sel] - J[1, 1]).max() <= 1e-9 * J.max()
        assert np.abs(xy[sel]).max() <= 1e-9 * J.max()
    a0, a90 = (tp.pair_section(sec, pat.g_outer, t).area for t in (0.0, math.pi / 2))
    if sec.shape == "hexagon":
        assert abs(a0 - a90) > 0.01 * a0


@pytest.mark.parametrize("change", ["turned", "deeper"])
def test_a_wrong_polygon_transmission_fails_verification(seg2, change):
    """A pattern turned by 10° per cut, or cut 2 % deeper, is caught by the transmission slices alone."""
    s, _ = seg2
    d, pat = s.resolved.design, s.pattern
    bad = {"turned": dataclasses.replace(pat, step=pat.step + math.radians(10)),
           "deeper": dataclasses.replace(pat, g_outer=pat.g_outer * 1.02, g_inner=pat.g_inner * 1.02)}[change]
    wrong = dataclasses.replace(d, extras={**d.extras, "transmission": bad})
    for which in ("outer", "inner"):
        v = verify_tube(d, which, tube_mesh(wrong, which))
        assert v.watertight and v.bodies == 1 and not v.holds
        assert v.problems and all(p.startswith("transmission cut") for p in v.problems), v.problems


@pytest.mark.parametrize("shape", SHAPES)
def test_a_printed_polygon_robot_builds_and_checks_without_fail(shape, tmp_path, capsys):
    d = printed_robot(shape)
    f = tmp_path / "robot.json"
    f.write_text(json.dumps(d))
    assert main(["build", "--no-step", str(f), "--no-figures", "-q", "-o", str(tmp_path / "out")]) == 0
    folder = tmp_path / "out" / d["name"]
    rep = json.loads((folder / "report.json").read_text())
    assert not [c for c in rep["checks"] if c["status"] == "fail"]
    t = rep["segments"][1]["transmission"]
    assert t["notches"] > 0
    for k in (1, 2):
        seg = json.loads((folder / f"{d['name']}_seg{k}" / "report.json").read_text())
        c610 = [c for c in seg["checks"] if c["code"] == "C610"]
        assert len(c610) == 2 and all(c["status"] == "pass" for c in c610)
        assert not [c for c in seg["checks"] if c["status"] == "fail"]
    capsys.readouterr()
    assert main(["check", str(f)]) == 0
    assert "FAIL" not in capsys.readouterr().out


@pytest.mark.parametrize("shape", SHAPES)
def test_a_transmission_the_uncut_tube_can_do_without_cuts_nothing(shape, tmp_path):
    """With a stiffness share the uncut tubes already keep (0.3 here) and their strain within the
    limit, the design cuts nothing (g = 0, decided by "uncut"), where it used to cut a 3e-9 mm
    sliver: segment 2's meshes are then the tubes built with no transmission at all, no slice is
    taken, and the build's report says so."""
    data = printed_robot(shape)
    data["segments"][1]["transmission"]["share_max"] = 0.3
    rr = with_transmission(resolve_robot(parse_robot(data)))
    s = rr.segments[1]
    assert (s.pattern.g_outer, s.pattern.g_inner) == (0.0, 0.0) and s.pattern_rule == ("uncut", "uncut")
    d = s.resolved.design
    bare = dataclasses.replace(d, extras={k: v for k, v in d.extras.items() if k != "transmission"})
    for which in ("outer", "inner"):
        got, want = tube_mesh(d, which), tube_mesh(bare, which)
        assert np.array_equal(got.vertices, want.vertices) and np.array_equal(got.faces, want.faces)
        assert len(transmission_planes(d, which)[0]) == 0
    f = tmp_path / "robot.json"
    f.write_text(json.dumps(data))
    assert main(["build", "--no-step", str(f), "-q", "--no-figures", "-o", str(tmp_path / "out")]) == 0
    rep = json.loads((tmp_path / "out" / data["name"] / "report.json").read_text())
    tx = rep["segments"][1]["transmission"]
    assert (tx["g_outer"], tx["g_inner"]) == (0.0, 0.0) and tx["decided_by"] == {"outer": "uncut", "inner": "uncut"}


def test_an_uncut_transmission_survives_design_and_reload(tmp_path, capsys):
    """``design`` writes g = 0 for the tubes the design left uncut; the file loads (0 is allowed)
    as the same pattern and checks without a FAIL."""
    data = printed_robot("square")
    data["segments"][1]["transmission"]["share_max"] = 0.3
    f = tmp_path / "robot.json"
    f.write_text(json.dumps(data))
    assert main(["design", str(f), "-o", str(tmp_path / "designed")]) == 0
    out = tmp_path / "designed" / f"{data['name']}.json"
    written = json.loads(out.read_text())
    tx = written["segments"][1]["transmission"]
    assert (tx["g_outer"], tx["g_inner"]) == (0, 0)
    a = resolve_robot(parse_robot(data)).segments[1].pattern
    b = resolve_robot(parse_robot(written)).segments[1].pattern
    assert a == b
    assert main(["check", str(out)]) == 0  # 1 would be a failed check

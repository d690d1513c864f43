"""Building a multi-segment robot: every tube's files, transmission notches in meshes and laser
files, the robot assembly and report."""

from __future__ import annotations

import dataclasses
import io
import json
import math
import zipfile

import ezdxf
import jsonschema
import numpy as np
import pytest

from cppr_fab.app.robot_build import build_robot, with_transmission
from cppr_fab.app.robot_file import parse_robot
from cppr_fab.fabrication import laser
from cppr_fab.fabrication import meshes as geometry
from cppr_fab.model.robot import resolve_robot

from helpers import ROOT, template

NAME = "sec5_two_segment_nitinol"


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("robot")
    res = build_robot(parse_robot(template(NAME)), out, figures=False, workspace_samples=2048, step=False)
    return out / NAME, res


@pytest.fixture(scope="module")
def rr():
    return with_transmission(resolve_robot(parse_robot(template(NAME))))


def test_every_tube_gets_every_file(built):
    folder, res = built
    assert res.failures == []
    for k in (1, 2):
        seg = folder / f"{NAME}_seg{k}"
        for f in ("outer.stl", "inner.stl", "outer.dxf", "inner.dxf", "outer.nc", "inner.nc", "assembly.3mf",
                  "report.json", "report.md", "design.resolved.json"):
            assert (seg / f).stat().st_size > 0, (k, f)
    with zipfile.ZipFile(folder / "assembly.3mf") as z:
        model = z.read("3D/3dmodel.model").decode()
    assert model.count("<object ") == 4  # all four tubes, home pose
    rep = json.loads((folder / "report.json").read_text())
    schema = json.loads((ROOT / "cppr_fab" / "schema" / "report.schema.json").read_text())
    v = jsonschema.Draft202012Validator({"$ref": "#/$defs/workspace", "$defs": schema["$defs"]})
    assert not list(v.iter_errors(rep["workspace"]))  # the robot's workspace has report.json's form
    assert rep["workspace"]["samples"] == 2048
    assert rep["segments"][1]["transmission"]["notches"] > 0
    assert {c["code"] for c in rep["checks"]} >= {"C701", "C702", "C703", "C704"}
    assert all(f in rep["files"] for f in ("assembly.3mf", "report.md", f"{NAME}_seg2/outer.nc"))


def test_transmission_removes_the_analytic_volume(rr):
    seg = rr.segments[1]
    d = dataclasses.replace(seg.design, chord_mm=0.001)
    plain = dataclasses.replace(d, extras={k: v for k, v in d.extras.items() if k != "transmission"})
    pat = seg.pattern
    for which, tube, g in (("outer", d.outer, pat.g_outer), ("inner", d.inner, pat.g_inner)):
        with_cuts = geometry.tube_mesh(d, which).volume
        without = geometry.tube_mesh(plain, which).volume
        r1, r2 = tube.od / 2, tube.od / 2 - tube.wall
        beta = g / (2 * r1)  # radial: each cut is an annular sector of half-angle β
        removed = pat.n * pat.h * 2 * beta * (r1**2 - r2**2)
        # the outlines are polygons at chord_mm: the error converges with the chord (outer tube, measured:
        # −2.8e-3 at the default 0.0033 mm, −2.9e-4 at 0.001 mm, −6.8e-5 at 0.0003 mm)
        assert without - with_cuts == pytest.approx(removed, rel=1e-3)


def test_laser_files_hold_the_transmission_cuts(rr, built):
    folder, _ = built
    seg = rr.segments[1]
    pat = seg.pattern
    for tube in ("outer", "inner"):
        job = laser.laser_job(seg.design, tube)
        cuts = [n for n in job.notches if n.kind == "transmission"]
        assert len(cuts) == 2 * pat.n
        # two opposite cuts per notch: centres half a turn apart, alternating 90° notch to notch
        ang = np.array([c.centre_angle_deg for c in cuts]).reshape(pat.n, 2)
        assert np.allclose((ang[:, 1] - ang[:, 0]) % 360, 180)
        nc = (folder / f"{NAME}_seg2" / f"{tube}.nc").read_text()
        assert len({line for line in nc.splitlines() if "transmission cut" in line and "of" in line}) == 2 * pat.n
        doc = ezdxf.read(io.StringIO((folder / f"{NAME}_seg2" / f"{tube}.dxf").read_text()))
        cut = [e for e in doc.modelspace() if e.dxf.layer == "CUT"]
        n_rows = seg.design.notches.n
        crossing = sum(c.crosses_seam for c in job.notches)
        assert len(cut) in (len(job.notches), len(job.notches) + crossing)
        assert len(cut) >= n_rows + 2 * pat.n
    # segment 1 has no transmission
    assert all(n.kind == "notch" for n in laser.laser_job(rr.segments[0].design, "outer").notches)


def test_transmission_angles_alternate(rr):
    pat = rr.segments[1].pattern
    a = np.degrees(pat.angles())
    assert np.allclose(np.diff(a) % 360, 90)
    assert math.isclose(pat.step, math.pi / 2)


def test_dxf_transmission_contours_are_the_pattern(rr):
    """Read the DXF back (ezdxf) and compare every transmission contour with the pattern itself,
    computed here from the Pattern (not from the laser job): X ∈ [s_j, s_j + h] from the tube's
    proximal end (design z s_j, plus inner_extension on the inner tube, which starts that much
    before the outer) and two arcs of g centred at r₁·(a_j − seam) and half a turn on, each shrunk
    by the electropolish allowance."""
    seg = rr.segments[1]
    d = seg.design
    fab = dataclasses.replace(d.fabrication, laser={**d.fabrication.laser, "dxf_seam": "extend"})
    d = dataclasses.replace(d, fabrication=fab)
    pat = seg.pattern
    e = d.fabrication.laser["electropolish_mm"]
    seam = math.radians(d.fabrication.laser["seam_angle_deg"])
    for tube, t, g, shift in (("outer", d.outer, pat.g_outer, 0.0), ("inner", d.inner, pat.g_inner, d.inner_extension)):
        r1 = t.od / 2
        P = 2 * math.pi * r1
        doc = ezdxf.read(io.StringIO(laser.dxf_bytes(d, tube).decode("utf-8")))
        boxes = []
        for ent in doc.modelspace().query("LWPOLYLINE[layer=='CUT']"):
            p = np.array([q[:2] for q in ent.get_points("xy")])
            boxes.append((p[:, 0].min(), p[:, 0].max(), p[:, 1].min(), p[:, 1].max()))
        boxes = np.array(boxes)
        x0s = pat.z_bases() + shift + e
        got = boxes[np.isin(np.round(boxes[:, 0], 9), np.round(x0s, 9))]
        assert len(got) == 2 * pat.n  # one closed contour per cut ("extend" keeps seam-crossers whole)
        for j, (x0, a) in enumerate(zip(pat.z_bases() + shift, pat.angles())):
            rows = got[np.isclose(got[:, 0], x0 + e, atol=1e-9)]
            assert np.allclose(rows[:, 1], x0 + pat.h - e, atol=1e-6)
            centres = 0.5 * (rows[:, 2] + rows[:, 3])
            want = np.array([r1 * (a - seam), r1 * (a + math.pi - seam)])
            gap = np.abs((centres[:, None] - want[None, :] + P / 2) % P - P / 2)  # distance around the tube
            assert np.all(gap.min(axis=1) <= 1e-6) and np.all(gap.min(axis=0) <= 1e-6)
            assert np.allclose(rows[:, 3] - rows[:, 2], g - 2 * e, atol=1e-6)  # radial: the arc removed is g


def test_robot_report_validates(built):
    from referencing import Registry, Resource

    folder, _ = built
    root = ROOT / "cppr_fab" / "schema"
    report_schema = json.loads((root / "report.schema.json").read_text())
    robot_schema = json.loads((root / "robot_report.schema.json").read_text())
    registry = Registry().with_resources([(s["$id"], Resource.from_contents(s)) for s in (report_schema, robot_schema)])
    v = jsonschema.Draft202012Validator(robot_schema, registry=registry)
    rep = json.loads((folder / "report.json").read_text())
    errors = sorted(v.iter_errors(rep), key=lambda e: list(e.path))
    assert not errors, [f"{list(e.path)}: {e.message}" for e in errors[:5]]
    bad = dict(rep, kind="pair")
    assert not v.is_valid(bad)


def test_a_tube_given_g_zero_gets_no_transmission_cut_in_any_file(tmp_path):
    """``g_outer: 0`` in the design file: segment 2's outer tube is not cut through the transmission
    (its laser job has no transmission cut and its mesh is the tube built with none), while the inner
    tube keeps its designed cuts; the robot builds with that in its report."""
    data = template("sec5_two_segment_nitinol")
    data["segments"][1]["transmission"]["g_outer"] = 0
    rr = with_transmission(resolve_robot(parse_robot(data)))
    seg = rr.segments[1]
    assert seg.pattern.g_outer == 0.0 and seg.pattern.g_inner > 1.0
    d = seg.resolved.design
    assert not [n for n in laser.laser_job(d, "outer").notches if n.kind == "transmission"]
    assert len([n for n in laser.laser_job(d, "inner").notches if n.kind == "transmission"]) == 2 * seg.pattern.n
    bare = dataclasses.replace(d, extras={k: v for k, v in d.extras.items() if k != "transmission"})
    got, want = geometry.tube_mesh(d, "outer"), geometry.tube_mesh(bare, "outer")
    assert np.array_equal(got.faces, want.faces) and np.array_equal(got.vertices, want.vertices)
    result = build_robot(parse_robot(data), tmp_path, figures=False, step=False)
    tx = result.report["segments"][1]["transmission"]
    assert tx["g_outer"] == 0.0 and tx["decided_by"]["outer"] == "design file"


def test_the_pattern_figure_data_holds_every_transmission_cut(rr):
    """The unwrapped pattern of segment 2 has both cuts of every transmission notch, where the laser
    job puts them: the same count, the job's X less the tube's proximal end (design z; the inner
    tube starts at z = −inner_extension), centres r₁·ψ at the job's centre angles, widths its
    removed arc (g for radial cuts); segment 1 (no transmission) has none."""
    from cppr_fab.report.unwrapped import notch_pattern

    seg = rr.segments[1]
    for tube in ("outer", "inner"):
        pat = notch_pattern(seg.resolved, tube)
        job = [n for n in laser.laser_job(seg.design, tube).notches if n.kind == "transmission"]
        assert len(pat["transmission"]) == len(job) == 2 * seg.pattern.n
        r1 = (seg.design.outer if tube == "outer" else seg.design.inner).od / 2
        got = sorted((round(z, 9), round(s, 9), arc) for z, _h, s, arc in pat["transmission"])
        z0 = 0.0 if tube == "outer" else -seg.design.inner_extension
        want = sorted((round(n.x_start + z0, 9), round(r1 * math.radians(n.centre_angle_deg), 9), n.arc_removed)
                      for n in job)
        assert [g[:2] for g in got] == [w[:2] for w in want]
        assert np.allclose([g[2] for g in got], [w[2] for w in want], rtol=1e-12, atol=0)
    assert notch_pattern(rr.segments[0].resolved, "outer")["transmission"] == []


def test_a_robot_build_counts_and_names_every_segments_check(tmp_path, capsys):
    """#18 item 1: the build's summary counts every segment's checks as ``check`` does (plus the
    C610 and C611 file checks only a build can run), and every warning and failure is one line naming code,
    segment, notch and message in the build's output, check's output and the robot's report.md."""
    import re

    from cppr_fab.app.cli import main

    path = str(ROOT / "templates" / f"{NAME}.json")
    assert main(["check", path, "--json"]) == 0
    every = json.loads(capsys.readouterr().out)  # check's own results: run_robot_checks, no build involved
    problems = [c for c in every if c["status"] != "pass"]
    assert [(c["code"], c["segment"]) for c in problems] == [("C501", 1)]  # the warning the issue saw
    assert main(["check", path, "--problems"]) == 0
    check_out = capsys.readouterr().out.splitlines()
    assert main(["build", "--no-step", path, "-o", str(tmp_path), "--no-figures"]) == 0
    build_err = capsys.readouterr().err.splitlines()

    summary = [ln for ln in build_err if ln.startswith("checks: ")]
    assert len(summary) == 1
    m = re.fullmatch(r"checks: (\d+) pass, (\d+) warn, (\d+) fail \((\d+) of them, C610, .* without them "
                     r"(\d+) pass, (\d+) warn, (\d+) fail, as check counts\)", summary[0])
    assert m, summary[0]
    total, n_mesh, without = [int(v) for v in m.groups()[:3]], int(m[4]), [int(v) for v in m.groups()[4:]]
    want = [sum(c["status"] == s for c in every) for s in ("pass", "warn", "fail")]
    assert without == want
    assert n_mesh == 8  # one C610 (its mesh) and one C611 (its laser files) per tube, two tubes per segment
    assert total == [want[0] + n_mesh, want[1], want[2]]  # every C610 passes (the robot build's own tests)

    report = (tmp_path / NAME / "report.md").read_text()
    for c in problems:
        for lines in (check_out, [ln for ln in build_err if ln[:5] in ("WARN ", "FAIL ")]):
            hits = [ln for ln in lines if f" {c['code']} " in ln]
            assert len(hits) == 1, (c["code"], lines)
            assert hits[0].startswith(f"{c['status'].upper()} {c['code']} {c['name']} segment {c['segment']}")
            assert hits[0].endswith(c["message"])
        assert f"segment {c['segment']}: {c['message']}" in report
    assert "0 failed checks" not in report and "1 warn" in report
    rep = json.loads((tmp_path / NAME / "report.json").read_text())
    assert rep["check_counts"] == dict(zip(("pass", "warn", "fail"), total))
    assert sum(s["check_counts"]["warn"] for s in rep["segments"]) == want[1] - sum(
        c["status"] == "warn" for c in every if c["segment"] is None)

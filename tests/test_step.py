"""STEP solids read back by a second reader (gmsh's OpenCASCADE import) and compared with
independent computations: the section model's exact volume (print cuts), the laser cut formula
from the DXF's own contours read back with ezdxf (laser cuts), the tube's span, the face types and
counts, and the print mesh's volume as the chord shrinks.

The STEP writer needs the optional extra ``step`` (in the test extra): these tests skip without
it outside CI and refuse to skip in CI.
"""

from __future__ import annotations

import dataclasses
import io
import math
import os
from collections import Counter

import numpy as np
import pytest

from cppr_fab.fabrication.placement import notch_cuts, ridge_profile, ridge_spans, tube_span
from cppr_fab.model.design import resolve
from cppr_fab.model.sections import notch_section, uncut_section
from cppr_fab.app.design_file import parse_design
from helpers import ROOT, template

TEMPLATES = ROOT / "templates"


def load_template(name):
    return parse_design(template(name))

try:
    import gmsh  # noqa: F401
    import OCP  # noqa: F401
    HAVE_STEP = True
except ImportError:  # pragma: no cover - the test extra has both
    HAVE_STEP = False

if not HAVE_STEP:
    if os.environ.get("CI"):
        raise RuntimeError("CI must run the STEP tests: install the test extra (cadquery-ocp-novtk, gmsh)")
    pytest.skip("the step extra (OCP) and gmsh are not installed", allow_module_level=True)

from cppr_fab.fabrication import step  # noqa: E402

TUBES = ("outer", "inner")
SINGLE = ["table1_nitinol", "nitinol_radial_s_curve", "design1_square_base_first", "design2_circle_tip_first",
          "design3_hexagon_arc160", "design5_hexagon_retroflexion", "design6_square_s_shape"]


def _read(data: bytes, tmp_path, name="part.step", mesh=False):
    """gmsh's view of a STEP file: [(name, volume, bbox)], face-type counts, and (mesh=True) the
    surface mesh's nodes and triangles."""
    import gmsh

    path = tmp_path / name
    path.write_bytes(data)
    gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        ents = gmsh.model.occ.importShapes(str(path))
        gmsh.model.occ.synchronize()
        solids = [(gmsh.model.getEntityName(d, t), gmsh.model.occ.getMass(d, t), gmsh.model.occ.getBoundingBox(d, t))
                  for d, t in ents if d == 3]
        faces = Counter(gmsh.model.getType(2, t) for _, t in gmsh.model.getEntities(2))
        surface = None
        if mesh:
            gmsh.option.setNumber("Mesh.MeshSizeMax", 0.3)
            gmsh.model.mesh.generate(2)
            gmsh.model.mesh.removeDuplicateNodes()
            tags, xyz, _ = gmsh.model.mesh.getNodes()
            _, _, tri = gmsh.model.mesh.getElements(2)
            index = {int(t): k for k, t in enumerate(tags)}
            surface = (xyz.reshape(-1, 3), np.vectorize(index.get)(np.asarray(tri[0], dtype=np.int64).reshape(-1, 3)))
        return ents, solids, faces, surface
    finally:
        gmsh.finalize()


def _ridge_area(d) -> float:
    """Cross-section area one ridge adds outside the outer tube, mm² (quadrature of the ridge's
    height above the outer surface across its width; the outer surface from the stock outline)."""
    from scipy.integrate import quad

    prof = ridge_profile(d)
    sec = d.outer.section
    w = prof.width / 2

    def surface_y(x):  # the outer surface's upper y at x, from the exact outline, not placement.py
        if sec.shape == "circle":
            return math.sqrt(max((sec.od / 2) ** 2 - x * x, 0.0))
        if sec.shape == "square":
            return sec.od / 2
        R = sec.across_flats / math.sqrt(3)  # a corner on +y; the faces beside it fall 1 in √3
        return R - abs(x) / math.sqrt(3)

    return quad(lambda x: prof.y_top - max(prof.y_floor, min(prof.y_top, surface_y(x))), -w, w,
                points=[0.0], epsabs=1e-13, epsrel=1e-13)[0]


def _print_volume(d, which) -> float:
    """The section model's exact volume of a printed tube, mm³: the stock section over the span,
    less each notch's removed area over its length, plus the ridges."""
    sec = (d.outer if which == "outer" else d.inner).section
    z0, z1 = tube_span(d, which)
    A = float(uncut_section(sec).area)
    zb, h, g, _ = notch_cuts(d, which)
    v = A * (z1 - z0) - sum((A - float(notch_section(sec, d.cut, gj).area)) * hj for gj, hj in zip(g, h) if gj > 0)
    if which == "outer" and d.ridges.enabled:
        v += 2 * _ridge_area(d) * sum(b - a for a, b in ridge_spans(d))
    return v


def _dxf_cut_areas(d, which) -> list[float]:
    """Every CUT contour's area on the unwrapped surface, mm², read back from the DXF with ezdxf
    (bulge arcs flattened to 1e-7 mm), not from the laser job."""
    import ezdxf
    from ezdxf import path as ezpath

    from cppr_fab.fabrication import laser

    doc = ezdxf.read(io.StringIO(laser.dxf_bytes(d, which).decode("utf-8")))
    out = []
    for e in doc.modelspace().query("LWPOLYLINE[layer=='CUT']"):
        pts = np.array([(v.x, v.y) for v in ezpath.make_path(e).flattening(1e-7)])
        out.append(0.5 * abs(float(np.dot(pts[:, 0], np.roll(pts[:, 1], -1)) - np.dot(np.roll(pts[:, 0], -1), pts[:, 1]))))
    return out


def _laser_volume(d, which) -> float:
    """A radially cut tube's volume, mm³: the stock annulus less, per cut, its outline area A on the
    unwrapped surface (radius ro) swept along the radius — (ro² − ri²)/(2 ro) · A."""
    sec = (d.outer if which == "outer" else d.inner).section
    ro, ri = sec.od / 2, sec.od / 2 - sec.wall
    z0, z1 = tube_span(d, which)
    return math.pi * (ro * ro - ri * ri) * (z1 - z0) - (ro * ro - ri * ri) / (2 * ro) * sum(_dxf_cut_areas(d, which))


def _designs():
    out = [(t, resolve(load_template(t)).design) for t in SINGLE]
    from cppr_fab.app.robot_build import with_transmission
    from cppr_fab.app.robot_file import load_robot
    from cppr_fab.model.robot import resolve_robot

    rr = with_transmission(resolve_robot(load_robot(TEMPLATES / "sec5_two_segment_nitinol.json")))
    out.append(("sec5 segment 1", rr.segments[0].resolved.design))
    return out


DESIGNS = _designs()


@pytest.mark.parametrize("label,design", DESIGNS, ids=[x[0] for x in DESIGNS])
@pytest.mark.parametrize("which", TUBES)
def test_step_tube_read_back(label, design, which, tmp_path):
    d = design
    data = step.tube_step_bytes(d, which)
    # the writer's options hold in every file, the first of a process too (OpenCASCADE resets them
    # when its first writer is made): mm, edges without pcurves
    assert b"SI_UNIT(.MILLI.,.METRE.)" in data and b"PCURVE(" not in data
    ents, solids, faces, _ = _read(data, tmp_path)
    assert [e[0] for e in ents] == [3], "one solid, nothing else at the top"
    (name, volume, bbox), = solids
    assert name.endswith(f"{d.name}_{which}")
    model = step.tube_model(d, which)
    expected = _laser_volume(d, which) if model == "laser" else _print_volume(d, which)
    # 1e-6 relative: the fillets' B-splines follow their curves to 1e-7 mm; the rest is exact
    assert volume == pytest.approx(expected, rel=1e-6)
    z0, z1 = tube_span(d, which)
    # gmsh pads a bounding box by 1e-7 mm
    assert bbox[2] == pytest.approx(z0, abs=1e-6) and bbox[5] == pytest.approx(z1, abs=1e-6)
    sec = (d.outer if which == "outer" else d.inner).section
    if sec.shape == "circle":
        assert faces["Cylinder"] >= 2, "true cylinders, not a faceted solid"
    if model == "laser":
        n_cuts = len(_dxf_cut_areas(d, which)) if d.fabrication.laser.get("dxf_seam", "split") == "extend" else None
        fillet = d.fabrication.laser.get("fillet_radius_mm", 0.0)
        # every cut: two axial and two end walls (planes), four fillet walls (ruled B-splines)
        from cppr_fab.fabrication.laser.job import laser_job

        cuts = len(laser_job(d, which).notches)
        if n_cuts is not None:
            assert n_cuts == cuts
        if fillet > 0:
            assert faces["BSpline surface"] == 4 * cuts
            assert faces["Plane"] == 4 * cuts + 2
    else:
        assert "BSpline surface" not in faces, "the print model's cuts are planes"


@pytest.mark.parametrize("name", ["table1_nitinol", "design3_hexagon_arc160"])
def test_step_surface_is_closed_and_inside_the_stock(name, tmp_path):
    """gmsh meshes the imported solid's surface: the mesh is watertight (trimesh), encloses the
    STEP volume within the meshing's own error, and every node lies in the stock."""
    import trimesh

    d = resolve(load_template(name)).design
    _, solids, _, (xyz, tri) = _read(step.tube_step_bytes(d, "inner"), tmp_path, mesh=True)
    m = trimesh.Trimesh(xyz, tri, process=True)
    assert m.is_watertight
    assert abs(m.volume) == pytest.approx(solids[0][1], rel=2e-2)  # chords of 0.3 mm on a curved wall
    z0, z1 = tube_span(d, "inner")
    assert xyz[:, 2].min() >= z0 - 1e-6 and xyz[:, 2].max() <= z1 + 1e-6
    sec = d.inner.section
    if sec.shape == "circle":
        r = np.hypot(xyz[:, 0], xyz[:, 1])
        assert r.max() <= sec.od / 2 + 1e-6 and r.min() >= sec.od / 2 - sec.wall - 1e-6


def test_assembly_step_has_both_named_tubes_in_place(tmp_path):
    d = resolve(load_template("table1_nitinol")).design
    shapes = {t: step.tube_shape(d, t) for t in TUBES}
    _, solids, _, _ = _read(step.assembly_step_bytes(d, shapes), tmp_path)
    names = [s[0].rsplit("/", 1)[-1] for s in solids]
    assert names == [f"{d.name}_outer", f"{d.name}_inner"]
    for (_, volume, bbox), t in zip(solids, TUBES):
        assert volume == pytest.approx(_laser_volume(d, t), rel=1e-6)
        assert bbox[2] == pytest.approx(tube_span(d, t)[0], abs=1e-6)


def test_step_is_byte_identical_run_to_run():
    d = resolve(load_template("design1_square_base_first")).design
    a = step.tube_step_bytes(d, "outer")
    assert a == step.tube_step_bytes(d, "outer")
    assert f"'{step.STEP_EPOCH}'".encode() in a[:2000], "the header's time stamp is fixed"


def test_stl_volume_converges_to_the_step_volume():
    """The print mesh's volume tends to the exact solid's as chord_mm shrinks. chord_mm is the
    sagitta s of the inscribed outlines, and an inscribed polygon misses about (2/3)·s of its
    perimeter in area: the relative error falls in proportion to the chord."""
    from cppr_fab.fabrication.meshes import tube_mesh
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    d0 = resolve(load_template("design2_circle_tip_first")).design
    props = GProp_GProps()
    BRepGProp.VolumeProperties_s(step.tube_shape(d0, "inner"), props)
    exact = props.Mass()
    errs = []
    for chord in (0.04, 0.01, 0.0025):
        m = tube_mesh(dataclasses.replace(d0, chord_mm=chord), "inner")
        errs.append(abs(m.volume / exact - 1))
        print(f"chord {chord} mm: STL/STEP volume = {m.volume / exact:.8f}")
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 2e-3
    # first order once the facet counts are large (at 0.04 mm their rounding up to a multiple of 4
    # still shows): the chord falls 4× from 0.01 to 0.0025 mm, the error with it within 12 %
    assert 3.5 < errs[1] / errs[2] < 4.5


def _distinct_rows(d, n):
    """The design with n notches, no two rows alike: row k's h and cuts stretched by different factors."""
    rows = tuple(dataclasses.replace(r, h=r.h * (1 + 2e-3 * k), g_outer=r.g_outer * (1 - 1e-3 * k),
                                     g_inner=r.g_inner * (1 - 1.5e-3 * k))
                 for k, r in enumerate(d.notches.rows[j % len(d.notches.rows)] for j in range(n)))
    return dataclasses.replace(d, notches=dataclasses.replace(d.notches, rows=rows))


@pytest.mark.parametrize("name,cut", [("design2_circle_tip_first", "flat"), ("design2_circle_tip_first", "radial"),
                                      ("design3_hexagon_arc160", "flat")])
def test_printed_tube_with_every_row_distinct_is_exact(name, cut, tmp_path):
    """A printed tube of 20 notches, no two alike (every notch's section its own: the stacked
    builder's hardest case), with ridges on the outer tube: each tube is a valid closed solid that
    gmsh reads back with the section model's exact volume, the tube's span and plane (and
    cylinder) faces only; the file is the same run to run."""
    from OCP.BRepCheck import BRepCheck_Analyzer

    d = resolve(load_template(name)).design
    d = _distinct_rows(dataclasses.replace(d, fabrication=dataclasses.replace(d.fabrication, cut=cut)), 20)
    assert d.cut == cut and len({(r.h, r.g_outer, r.g_inner) for r in d.notches.rows}) == 20
    for which in TUBES:
        shape = step.tube_shape(d, which)
        assert BRepCheck_Analyzer(shape).IsValid()
        data = step.tube_step_bytes(d, which, shape)
        if which == "inner" and cut == "flat" and d.shape == "circle":  # once: a file per test is enough
            assert data == step.tube_step_bytes(d, which)
        ents, solids, faces, _ = _read(data, tmp_path)
        assert [e[0] for e in ents] == [3]
        (_, volume, bbox), = solids
        # every face exact (planes and cylinders of the sections' own lines and circles)
        assert volume == pytest.approx(_print_volume(d, which), rel=1e-6)
        z0, z1 = tube_span(d, which)
        assert bbox[2] == pytest.approx(z0, abs=1e-6) and bbox[5] == pytest.approx(z1, abs=1e-6)
        assert set(faces) <= {"Plane", "Cylinder"}
        if d.shape == "circle":
            assert faces["Cylinder"] >= 2 * 20


def test_repeated_sections_are_made_once(monkeypatch):
    """A printed tube's 2D booleans (its distinct sections and their neighbours' differences) are
    made once each: a design of two repeated rows costs the same number at 14 notches as at 28."""
    from cppr_fab.fabrication import step_print

    made = []
    real = step_print._unified
    monkeypatch.setattr(step_print, "_unified", lambda s: made.append(s) or real(s))
    d = resolve(load_template("design2_circle_tip_first")).design
    counts = []
    for n in (7, 14):
        made.clear()
        step.tube_shape(dataclasses.replace(d, notches=dataclasses.replace(d.notches, rows=d.notches.rows[:2] * n)),
                        "outer")
        counts.append(len(made))
    assert counts[0] == counts[1] > 0


def test_stacked_faces_sewn_as_a_fallback_give_the_same_solid():
    """The fallback of the stacked builder (faces sewn, should a stack's edges not pair up) closes the
    same faces into a valid solid of the same volume, oriented with the material inside."""
    from OCP.BRepCheck import BRepCheck_Analyzer
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    from cppr_fab.fabrication import step_slabs

    d = resolve(load_template("design2_circle_tip_first")).design
    d = dataclasses.replace(d, notches=dataclasses.replace(d.notches, rows=d.notches.rows[:3]))
    shape = step.tube_shape(d, "outer")
    again = step_slabs.sewn([f.Reversed() if k % 2 else f for k, f in enumerate(step_slabs.faces(shape))])
    assert BRepCheck_Analyzer(again).IsValid()
    props = GProp_GProps()
    BRepGProp.VolumeProperties_s(again, props)
    assert props.Mass() == pytest.approx(_print_volume(d, "outer"), rel=1e-9)


def test_robot_transmission_cuts_are_in_the_step(tmp_path):
    """Segment 2's tubes carry the transmission cuts of the laser job (the DXF) in the STEP."""
    from cppr_fab.app.robot_build import with_transmission
    from cppr_fab.app.robot_file import load_robot
    from cppr_fab.fabrication.laser.job import laser_job
    from cppr_fab.model.robot import resolve_robot

    rr = with_transmission(resolve_robot(load_robot(TEMPLATES / "sec5_two_segment_nitinol.json")))
    d = rr.segments[1].resolved.design
    job = laser_job(d, "inner")
    assert sum(n.kind == "transmission" for n in job.notches) > 100
    from OCP.BRepCheck import BRepCheck_Analyzer
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    shape = step.tube_shape(d, "inner")
    assert BRepCheck_Analyzer(shape).IsValid()
    props = GProp_GProps()
    BRepGProp.VolumeProperties_s(shape, props)
    assert props.Mass() == pytest.approx(_laser_volume(d, "inner"), rel=1e-6)


def test_build_writes_step_by_default_and_says_so(tmp_path):
    """With the extra installed a plain build writes the STEP files (the Python API's default as the
    command's); ``--no-step`` skips them and report.md says why."""
    import json

    from cppr_fab.app import cli
    from cppr_fab.app.build import build

    r = build(load_template("design2_circle_tip_first"), tmp_path, figures=False)
    for f in ("outer.step", "inner.step", "assembly.step"):
        assert f in r.files and (r.folder / f).stat().st_size > 0
    rep = json.loads((r.folder / "report.json").read_text())
    assert rep["step"]["written"] and rep["step"]["model"] == {"outer": "print", "inner": "print"}
    assert "| STEP solids | outer.step, inner.step, assembly.step: exact B-rep" in (r.folder / "report.md").read_text()
    out = tmp_path / "b"
    assert cli.main(["build", str(TEMPLATES / "design2_circle_tip_first.json"), "-q", "--no-figures", "--no-step",
                     "-o", str(out)]) == 0
    folder = out / "design2_circle_tip_first"
    assert not list(folder.glob("*.step"))
    rep2 = json.loads((folder / "report.json").read_text())
    assert rep2["step"] == {"written": False, "reason": "--no-step"}
    import jsonschema

    schema = json.loads((ROOT / "cppr_fab" / "schema" / "report.schema.json").read_text())
    for r_ in (rep, rep2):
        jsonschema.Draft202012Validator(schema).validate(r_)
    assert "| STEP solids | not written (--no-step) |" in (folder / "report.md").read_text()


def test_without_the_extra_build_says_so_and_build_step_exits_2(tmp_path, monkeypatch, capsys):
    from cppr_fab.app import cli
    from cppr_fab.app.build import build

    monkeypatch.setattr(step, "step_available", lambda: False)
    out = tmp_path / "o"
    code = cli.main(["build", str(TEMPLATES / "design2_circle_tip_first.json"), "--step", "-o", str(out)])
    assert code == 2
    assert "'step'" in capsys.readouterr().err
    assert not out.exists()
    r = build(load_template("design2_circle_tip_first"), tmp_path / "plain", figures=False)
    assert not any(f.endswith(".step") for f in r.files)
    assert "| STEP solids | not written: install cppr-fab[step]" in (r.folder / "report.md").read_text()

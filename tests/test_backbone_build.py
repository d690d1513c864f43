"""Deep cuts and uncut inner tubes through every output (issue 12, item 1): meshes, laser jobs, checks,
report. Mesh slices are measured independently of the builder: a thin slab around each notch's
middle is cut out of the finished mesh (manifold3d trim) and its mass properties (trimesh) give the
slice's area, centroid and second moment, compared with the section model."""

from __future__ import annotations

import copy
import json

import manifold3d
import numpy as np
import pytest
import trimesh

from cppr_fab.app.build import build
from cppr_fab.app.design_file import parse_design
from cppr_fab.fabrication.laser import laser_job
from cppr_fab.fabrication.meshes import build_meshes
from cppr_fab.model.design import resolve
from cppr_fab.model.sections import notch_section
from helpers import template
from test_backbone import DESIGN4, uncut_inner_table


def slab_section(mesh, z: float, half: float) -> dict:
    """Area, centroid x and ∫(x − x̄)² dA of the mesh's cross-section at z, from the slab |z' − z| ≤ half:
    volume / 2·half, and the slab's inertia minus the thickness term A (2 half)³/12."""
    m = manifold3d.Manifold(manifold3d.Mesh64(vert_properties=np.array(mesh.vertices, np.float64, order="C"),
                                              tri_verts=np.array(mesh.faces, np.uint64, order="C")))
    slab = m.trim_by_plane((0.0, 0.0, 1.0), z - half).trim_by_plane((0.0, 0.0, -1.0), -(z + half))
    out = slab.to_mesh64()
    t = trimesh.Trimesh(np.asarray(out.vert_properties)[:, :3], np.asarray(out.tri_verts), process=False)
    thick = 2 * half
    area = t.volume / thick
    # moment_inertia is about the centre of mass (density 1): I_yy = ∫ (x − x̄)² + (z − z̄)² dV
    ixx = t.moment_inertia[1, 1] - area * thick**3 / 12.0
    return {"area": area, "cx": t.center_mass[0], "I": ixx / thick}


def check_slices(design, meshes, rtol: float):
    nt = design.notches
    zb = nt.z_bases(design.base_length)
    for which, mesh in (("outer", meshes.outer), ("inner", meshes.inner)):
        tube = design.outer if which == "outer" else design.inner
        for j, row in enumerate(nt.rows):
            g = row.g_outer if which == "outer" else row.g_inner
            phi = row.phi_outer if which == "outer" else row.phi_inner
            p = notch_section(tube.section, design.cut, g)
            got = slab_section(mesh, zb[j] + row.h / 2, min(0.1, row.h / 4))
            s = 1.0 if np.cos(phi) > 0 else -1.0  # backbone toward s·x
            where = f"{which} notch {j + 1} (g = {g:.4g} mm)"
            assert got["area"] == pytest.approx(float(p.area), rel=rtol), where
            assert got["I"] == pytest.approx(float(p.I), rel=rtol), where
            assert got["cx"] == pytest.approx(s * float(p.gamma), rel=rtol, abs=1e-9), where


@pytest.fixture(scope="module")
def design4():
    return resolve(parse_design(DESIGN4)).design


def test_design4_meshes_match_the_section_model_past_the_bore(design4):
    """Square tubes: the mesh outlines are exact, so the slab measures agree to rounding (1e-9)."""
    assert max(r.g_outer for r in design4.notches.rows) > 7.11
    check_slices(design4, build_meshes(design4), 1e-9)


def test_design4_builds_and_passes_its_backbone_checks(design4, tmp_path):
    result = build(design4, tmp_path, figures=False, step=False)
    report = json.loads((result.folder / "report.json").read_text())
    by = {(c["code"], c["notch"]): c for c in report["checks"]}
    for j in range(1, design4.notches.n + 1):
        for code in ("C601", "C602"):
            assert by[(code, j)]["status"] == "pass", by[(code, j)]["message"]
            assert by[(code, j)]["value"] >= 0.8 * (1 - 1e-9)  # the default print backbone
    # the build's own mesh verification (C610: slices at every notch vs the section model) holds past the bore
    c610 = [c for c in report["checks"] if c["code"] == "C610"]
    assert c610 and all(c["status"] == "pass" for c in c610), [c["message"] for c in c610]
    for name in ("outer.stl", "inner.stl", "report.md"):
        assert (result.folder / name).stat().st_size > 0


def test_uncut_inner_tube_meshes_and_checks(tmp_path):
    d = resolve(parse_design(uncut_inner_table())).design
    meshes = build_meshes(d)
    check_slices(d, meshes, 1e-9)
    inner = trimesh.Trimesh(meshes.inner.vertices, meshes.inner.faces, process=False)
    sec = d.inner.section
    assert inner.volume == pytest.approx(float(notch_section(sec, "flat", 0.0).area) * d.inner_length, rel=1e-12)
    result = build(d, tmp_path, figures=False, step=False)
    report = json.loads((result.folder / "report.json").read_text())
    c503 = [c for c in report["checks"] if c["code"] == "C503"]
    assert [c["status"] for c in c503] == ["pass"] * 3 and all("uncut" in c["message"] for c in c503)
    assert all(c["status"] == "pass" for c in report["checks"] if c["code"] == "C610")
    assert result.failures == [] or all("C60" not in f for f in result.failures)


def _laser_with_uncut_inner(rows):
    data = copy.deepcopy(template("table1_nitinol"))
    for j in rows:
        data["notches"]["rows"][j]["g_inner"] = 0
    data.setdefault("fabrication", {}).setdefault("laser", {})["mark_tubes"] = "both"
    return parse_design(data)


def test_laser_jobs_skip_the_uncut_inner_notches():
    d = _laser_with_uncut_inner([0, 2, 4])
    inner, outer = laser_job(d, "inner"), laser_job(d, "outer")
    assert [n.index for n in inner.notches] == [1, 3, 5, 6, 7, 8, 9]
    assert len(outer.notches) == 10
    # the inner marks name the notches that are cut, with the right numbers, and the tip
    labels = sorted({m.label for m in inner.marks})
    assert labels == sorted([f"notch {j + 1} base" for j in (1, 3, 5, 6, 7, 8, 9)] + ["tip"])
    check_slices(d, build_meshes(d), 0.03)  # nitinol circles: chord error bounds I to ~2.5 %


def test_a_tube_with_no_notch_at_all_gets_an_empty_job(tmp_path):
    d = _laser_with_uncut_inner(range(10))
    job = laser_job(d, "inner")
    assert job.notches == () or list(job.notches) == []
    result = build(d, tmp_path, figures=False, step=False)
    gcode = (result.folder / "inner.nc").read_text()
    assert "then 0 notches" in gcode
    assert "M3" in gcode  # the marks (mark_tubes: both) are still cut
    dxf = (result.folder / "inner.dxf").read_bytes()
    assert b"OUTLINE" in dxf

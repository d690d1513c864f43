"""Mesh verification (cppr_fab.fabrication.verify): the slicer against closed forms and manifold3d's
slicer, the tessellation bound against exact polygon clipping, every template's meshes holding, and
meshes made wrong on purpose failing it (and failing the build with C610)."""

from __future__ import annotations

import json
import math

import manifold3d
import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st

from cppr_fab.fabrication import placement, solids
from cppr_fab.fabrication.meshes import build_meshes, print_pose, tube_mesh
from cppr_fab.fabrication.plate import plate_parts
from cppr_fab.fabrication.verify import (ROUNDING, notch_planes, slice_moments, tessellation_bound, verify_pose,
                                         verify_tube)
from cppr_fab.model.section_polygons import notch_polygons, polygon_properties
from cppr_fab.model.sections import notch_section
from cppr_fab.model.values import TubeSection

from test_geometry import HAND_MADE, TEMPLATES, _load_template, analytic_volume, stock_area, tube_parts

PI = math.pi


# ---------------------------------------------------------------------------------------------
# the slicer


def test_box_slices_are_exact_and_planes_off_the_mesh_are_empty():
    box = trimesh.creation.box(bounds=[[100.0, -50.0, 10.0], [102.0, -47.0, 15.0]])
    area, cx, cy = slice_moments(box, [12.5, 11.0, 14.9, 20.0])
    assert area[:3] == pytest.approx([6.0] * 3, rel=1e-14)
    assert cx[:3] == pytest.approx([101.0] * 3, rel=1e-14) and cy[:3] == pytest.approx([-48.5] * 3, rel=1e-14)
    assert area[3] == 0.0 and math.isnan(cx[3])


def test_inside_out_box_slices_to_negative_area():
    box = trimesh.creation.box(extents=[2.0, 3.0, 5.0])
    flipped = trimesh.Trimesh(box.vertices, box.faces[:, ::-1], process=False)
    assert slice_moments(flipped, [0.0])[0][0] == pytest.approx(-6.0)


@pytest.mark.parametrize("name", ["table1_circle_flat", "circle_radial", "printed_hexagon"])
def test_slices_agree_with_the_tessellated_polygons_and_with_manifold3d(name):
    """Against the clipped polygons of sections.py (float64: 1e-9) and manifold3d's own slice of the
    same triangles (its Clipper2 cross-sections round coordinates to ~1e-8 mm, which moves the area of
    a 0.3 mm², 8 mm-perimeter slice by ~1e-7 relative: 1e-6, and centroids by ~1e-8 mm: 1e-7 mm)."""
    d = HAND_MADE[name]
    for which in ("outer", "inner"):
        mesh = getattr(build_meshes(d), which)
        sec, g, sign = tube_parts(d, which)
        zs, j = notch_planes(d, which)
        area, cx, cy = slice_moments(mesh, zs)
        solid = manifold3d.Manifold(manifold3d.Mesh64(vert_properties=np.array(mesh.vertices),
                                                      tri_verts=np.array(mesh.faces, dtype=np.uint64)))
        for k, z in enumerate(zs):
            ref = polygon_properties(notch_polygons(sec, d.cut, g[j[k]], d.chord_mm))
            assert area[k] == pytest.approx(ref["area"], rel=1e-9)
            assert cx[k] == pytest.approx(sign[j[k]] * ref["cx"], abs=1e-9 * sec.half_extent)
            assert cy[k] == pytest.approx(0.0, abs=1e-9 * sec.half_extent)
            other = polygon_properties([np.asarray(p) for p in solid.slice(float(z)).to_polygons()])
            assert area[k] == pytest.approx(other["area"], rel=1e-6)
            assert cx[k] == pytest.approx(other["cx"], abs=1e-7)


def test_notch_planes_are_inside_every_notch():
    d = HAND_MADE["table1_circle_flat"]
    zs, j = notch_planes(d, "outer")
    z, h, _, _ = placement.notch_cuts(d, "outer")
    assert len(zs) == 3 * d.notches.n and j.tolist() == sorted(j.tolist())
    lo, hi = z[j], (z + h)[j]
    assert np.all(zs > lo) and np.all(zs < hi)
    assert np.allclose(zs[0::3] - z, d.chord_mm) and np.allclose(z + h - zs[2::3], d.chord_mm)
    assert np.allclose(zs[1::3], z + h / 2)


# ---------------------------------------------------------------------------------------------
# the tessellation bound


@settings(max_examples=60, deadline=None, derandomize=True)
@given(cut=st.sampled_from(["flat", "radial"]), od=st.floats(2.0, 12.0), wall_share=st.floats(0.04, 0.2),
       g_share=st.floats(0.02, 0.97), chord_share=st.floats(0.01, 0.24))
def test_tessellation_bound_holds_for_the_tessellated_section(cut, od, wall_share, g_share, chord_share):
    """The exactly clipped tessellated section (what the mesh slices to, to 1e-9) differs from the
    closed forms by no more than the bound, in area and in centroid."""
    sec = TubeSection("circle", od, od * wall_share)
    g = g_share * (sec.depth_max if cut == "flat" else PI * od)
    chord = chord_share * sec.wall
    T = polygon_properties(notch_polygons(sec, cut, g, chord))
    E = notch_section(sec, cut, g)
    dA, dM = (float(v[0]) for v in tessellation_bound(sec, cut, [g], [float(E.gamma)], chord))
    assert abs(T["area"] - float(E.area)) <= dA * (1 + 1e-9) + 1e-12 * float(E.area)
    assert math.hypot(T["cx"] - float(E.gamma), T["cy"]) <= dM / T["area"] * (1 + 1e-9) + 1e-12 * od
    # and it is a bound of the chord-error kind: at most the kept perimeter × chord_mm (≤ both circles')
    assert dA <= 2 * PI * (od - sec.wall) * chord


def test_tessellation_bound_shrinks_with_the_chord_and_is_zero_for_flat_sided_tubes():
    sec = TubeSection("circle", 4.02, 0.16)
    bounds = [float(tessellation_bound(sec, "flat", [3.6], [1.7], c)[0][0]) for c in (0.04, 0.02, 0.01, 0.005)]
    assert all(a > b for a, b in zip(bounds, bounds[1:]))
    assert bounds[-1] < bounds[0] / 8  # O(chord) or faster
    for shape in ("square", "hexagon"):
        assert tessellation_bound(TubeSection(shape, 10.0, 1.0), "flat", [6.0], [1.0], 0.01)[0][0] == 0.0


# ---------------------------------------------------------------------------------------------
# meshes that hold


@pytest.mark.parametrize("path", TEMPLATES, ids=[p.stem for p in TEMPLATES])
def test_every_template_mesh_holds(path):
    d = _load_template(path)
    m = build_meshes(d)
    for which in ("outer", "inner"):
        mesh = getattr(m, which)
        v = verify_tube(d, which, mesh)
        assert v.holds, v.problems
        assert v.watertight and v.bodies == 1 and v.planes == 3 * d.notches.n
        assert v.volume_mm3 == pytest.approx(analytic_volume(d, which), rel=1e-9)
        assert v.area_deviation <= v.area_bound and v.centroid_deviation_mm <= v.centroid_bound_mm
        if d.shape != "circle":  # exact outlines: only rounding is allowed
            assert v.area_bound == ROUNDING
        assert verify_pose(mesh, print_pose(mesh, flip=True), v).holds
        # the copy on the print plate (plate.3mf) is that mesh moved too
        _, [(_, placed)] = plate_parts([(which, print_pose(mesh))], d.fabrication.printer["bed_mm"])
        assert verify_pose(mesh, placed, v).holds


def test_a_notch_cell_is_a_sound_mesh_of_exact_volume():
    """tube_mesh over one periodic cell (half a rigid part each side of a notch): the piece the
    finite-element model meshes."""
    d = HAND_MADE["table1_circle_flat"]
    z, h, g, _ = placement.notch_cuts(d, "outer")
    c = d.notches.c
    za, zb = z[3] - c / 2, z[3] + h[3] + c / 2
    cell = tube_mesh(d, "outer", (za, zb))
    assert cell.is_watertight and cell.is_winding_consistent and cell.body_count == 1
    sec = d.outer.section
    full = stock_area(sec, d.chord_mm)
    notch = polygon_properties(notch_polygons(sec, d.cut, g[3], d.chord_mm))["area"]
    assert cell.volume == pytest.approx(full * (zb - za) - (full - notch) * h[3], rel=1e-9)
    assert cell.bounds[:, 2].tolist() == [za, zb]
    # a range cutting through a notch opens it at the range's end
    half = tube_mesh(d, "outer", (za, z[3] + h[3] / 2))
    assert half.is_watertight and half.volume == pytest.approx(full * (z[3] - za) + notch * h[3] / 2, rel=1e-9)
    with pytest.raises(ValueError, match="overlap"):
        tube_mesh(d, "outer", (-5.0, -1.0))


# ---------------------------------------------------------------------------------------------
# meshes made wrong on purpose


def _shift_cutter(monkeypatch, n: int, notch: int, dz: float = 0.0, dx: float = 0.0):
    """Make the builder misplace cutter ``notch`` of ``n``: by dz along the axis or dx across it."""
    real_cuts, real_polygon = solids.notch_cuts, solids._cutter_polygon

    def cuts(design, which):
        z, h, g, s = real_cuts(design, which)
        return z + np.where(np.arange(len(z)) == notch, dz, 0.0), h, g, s

    calls = iter(range(10**6))  # the builder outlines the cutters in notch order, tube by tube

    def polygon(*args):
        poly = real_polygon(*args)
        return poly + np.array([dx, 0.0]) if next(calls) % n == notch else poly

    monkeypatch.setattr(solids, "notch_cuts", cuts)
    monkeypatch.setattr(solids, "_cutter_polygon", polygon)


@pytest.mark.parametrize("name, notch, dz, dx", [
    ("table1_circle_flat", 4, 0.2, 0.0), ("table1_circle_flat", 7, -0.2, 0.0), ("table1_circle_flat", 2, 0.0, 0.2),
    ("table1_circle_flat", 6, 0.0, -0.2), ("circle_radial", 1, 0.2, 0.0), ("circle_radial", 2, 0.0, 0.2),
    ("printed_hexagon", 1, 0.0, 0.2), ("printed_square", 2, -0.2, 0.0),
])
def test_a_cutter_moved_by_0_2_mm_fails_verification(monkeypatch, name, notch, dz, dx):
    d = HAND_MADE[name]
    _shift_cutter(monkeypatch, d.notches.n, notch, dz, dx)
    for which in ("outer", "inner"):
        v = verify_tube(d, which, tube_mesh(d, which))
        assert v.watertight and v.bodies == 1  # still a sound solid: only the section model sees it
        assert not v.holds
        assert any(p.startswith(f"notch {notch + 1}:") for p in v.problems), v.problems


def test_unsound_meshes_fail_verification():
    d = HAND_MADE["printed_square"]
    mesh = tube_mesh(d, "outer")
    holed = trimesh.Trimesh(mesh.vertices, mesh.faces[1:], process=False)
    assert "not watertight" in verify_tube(d, "outer", holed).problems[0]
    twice = trimesh.Trimesh(np.vstack([mesh.vertices, mesh.vertices + [0.0, 50.0, 0.0]]),
                            np.vstack([mesh.faces, mesh.faces + len(mesh.vertices)]), process=False)
    assert any("2 bodies" in p for p in verify_tube(d, "outer", twice).problems)
    inside_out = trimesh.Trimesh(mesh.vertices, mesh.faces[:, ::-1], process=False)
    assert any("not positive" in p for p in verify_tube(d, "outer", inside_out).problems)
    v = verify_tube(d, "outer", mesh)
    assert v.holds
    other = tube_mesh(d, "inner")
    assert not verify_pose(mesh, print_pose(other), v).holds  # other faces
    # the print pose must be the verified mesh turned and moved: not mirrored, not distorted
    assert verify_pose(mesh, print_pose(mesh), v).holds and verify_pose(mesh, print_pose(mesh, flip=True), v).holds
    mirrored = trimesh.Trimesh(np.asarray(print_pose(mesh).vertices) * [1.0, -1.0, 1.0], mesh.faces, process=False)
    assert any("turned and moved" in p for p in verify_pose(mesh, mirrored, v).problems)
    dented = np.array(print_pose(mesh).vertices)
    dented[7] += [0.0, 0.0, 1e-3]
    assert not verify_pose(mesh, trimesh.Trimesh(dented, mesh.faces, process=False), v).holds


def test_a_wrong_mesh_fails_the_build_with_c610(monkeypatch, tmp_path):
    from cppr_fab.app.build import build
    from cppr_fab.app.design_file import load_design

    d = load_design(TEMPLATES[[p.stem for p in TEMPLATES].index("table1_nitinol")])
    _shift_cutter(monkeypatch, 10, 3, dz=0.2)
    result = build(d, tmp_path, step=False)
    assert any(f.startswith("C610 fab.mesh_verified notch 4") for f in result.failures), result.failures
    report = json.loads((tmp_path / "table1_nitinol" / "report.json").read_text())
    for tube in ("outer", "inner"):
        v = report["tubes"][tube]["verified"]
        assert v["holds"] is False and v["area"]["notch"] == 4 and v["area"]["worst_relative_deviation"] > 0.5


# ---------------------------------------------------------------------------------------------
# transmission cuts (a robot segment's symmetric pairs)


def _clip(poly: np.ndarray, n: np.ndarray, d: float) -> np.ndarray:
    """Sutherland–Hodgman: the part of convex polygon ``poly`` with p·n ≤ d."""
    out = []
    for i in range(len(poly)):
        p, q = poly[i], poly[(i + 1) % len(poly)]
        sp, sq = p @ n - d, q @ n - d
        if sp <= 0:
            out.append(p)
        if sp * sq < 0:
            out.append(p + (q - p) * (sp / (sp - sq)))
    return np.array(out).reshape(-1, 2)


def _moments(poly: np.ndarray) -> np.ndarray:
    """(A, ∫x, ∫y, ∫x², ∫y², ∫xy) of a CCW polygon by Green's theorem."""
    if len(poly) < 3:
        return np.zeros(6)
    (xp, yp), (xq, yq) = poly.T, np.roll(poly, -1, axis=0).T
    c = xp * yq - xq * yp
    return np.array([c.sum() / 2, ((xp + xq) * c).sum() / 6, ((yp + yq) * c).sum() / 6,
                     ((xp * xp + xp * xq + xq * xq) * c).sum() / 12, ((yp * yp + yp * yq + yq * yq) * c).sum() / 12,
                     ((xp * yq + 2 * xp * yp + 2 * xq * yq + xq * yp) * c).sum() / 24])


def _pair_region_moments(sec: TubeSection, cut: str, g: float, a: float, chord: float) -> np.ndarray:
    """The tessellated annulus with a transmission pair at angle a removed, clipped exactly."""
    from cppr_fab.model.outline import inner_polygon, outer_polygon

    outer, bore = outer_polygon(sec, chord), inner_polygon(sec, chord)
    u = np.array([math.cos(a), math.sin(a)])
    r1 = sec.od / 2
    if cut == "flat":  # kept: |p·u| ≤ r1 − g, one convex strip
        keep = [lambda P: _clip(_clip(P, u, r1 - g), -u, r1 - g)]
    else:  # kept: two cones of polar angle a + [β, π − β] and its mirror, each convex
        beta = g / (2 * r1)
        keep = []
        for base in (a, a + PI):
            lo, hi = base + beta, base + PI - beta
            n_lo = np.array([math.sin(lo), -math.cos(lo)])  # p·n_lo ≤ 0: left of the ray at lo
            n_hi = np.array([-math.sin(hi), math.cos(hi)])  # right of the ray at hi
            keep.append(lambda P, n_lo=n_lo, n_hi=n_hi: _clip(_clip(P, n_lo, 0.0), n_hi, 0.0))
    return sum(_moments(k(outer)) - _moments(k(bore)) for k in keep)


@settings(max_examples=80, deadline=None, derandomize=True)
@given(cut=st.sampled_from(["flat", "radial"]), od=st.floats(1.0, 6.0), wall_share=st.floats(0.04, 0.25),
       beta=st.floats(0.05, 1.45), a=st.floats(0.0, 2 * PI), chord_share=st.floats(0.01, 0.24))
def test_the_transmission_bound_holds_for_the_tessellated_pair(cut, od, wall_share, beta, a, chord_share):
    """The exactly clipped tessellated pair (what the mesh slices to) against the closed forms the
    verification uses, within its bound, for every quantity and any angle of the pair."""
    from cppr_fab.fabrication.verify import _pair_bands
    from cppr_fab.model.sections import uncut_section
    from cppr_fab.model.transmission import cut_from_half_angle, symmetric_moments
    from cppr_fab.model.values import Tube

    sec = TubeSection("circle", od, od * wall_share)
    tube = Tube(sec, None)
    g = float(cut_from_half_angle(tube, cut, beta))
    chord = chord_share * sec.wall
    T = _pair_region_moments(sec, cut, g, a, chord)
    full, one = uncut_section(sec), notch_section(sec, cut, g)
    ia, il = (float(v) for v in symmetric_moments(tube, cut, g))
    c, s = math.cos(a), math.sin(a)
    E = np.array([float(full.area - 2 * (full.area - one.area)), 0.0, 0.0, ia * c * c + il * s * s,
                  ia * s * s + il * c * c, (ia - il) * s * c])
    bands = _pair_bands(sec, cut, g, chord)
    b0, b1, b2 = max(b for _, b in bands), sum(r * b for r, b in bands), sum(r * r * b for r, b in bands)
    slack = 1e-12 * float(full.I)
    assert abs(T[0] - E[0]) <= b0 * (1 + 1e-9) + 1e-12 * float(full.area)
    assert abs(T[1]) <= b1 * (1 + 1e-9) + slack and abs(T[2]) <= b1 * (1 + 1e-9) + slack
    assert np.all(np.abs(T[3:5] - E[3:5]) <= b2 * (1 + 1e-9) + slack)
    assert abs(T[5] - E[5]) <= b2 / 2 * (1 + 1e-9) + slack


def test_second_moment_slices_of_a_box_are_exact():
    box = trimesh.creation.box(bounds=[[1.0, -2.0, 0.0], [3.0, 1.0, 4.0]])  # 2 × 3 in x, y
    from cppr_fab.fabrication.verify import slice_second_moments

    A, mx, my, ixx, iyy, ixy = (float(v[0]) for v in slice_second_moments(box, [1.5]))
    assert A == pytest.approx(6.0, rel=1e-14)
    assert (mx, my) == pytest.approx((6.0 * 2.0, 6.0 * -0.5), rel=1e-14)
    # about the origin: A (c² + side²/12) and A cx cy (the parallel-axis theorem)
    assert ixx == pytest.approx(6.0 * (4.0 + 4.0 / 12), rel=1e-13)
    assert iyy == pytest.approx(6.0 * (0.25 + 9.0 / 12), rel=1e-13)
    assert ixy == pytest.approx(6.0 * 2.0 * -0.5, rel=1e-13)


def _robot_segments():
    from cppr_fab.app.robot_build import with_transmission
    from cppr_fab.app.robot_file import load_robot
    from cppr_fab.model.robot import resolve_robot
    from helpers import ROBOT_TEMPLATES

    return [s for p in ROBOT_TEMPLATES for s in with_transmission(resolve_robot(load_robot(p))).segments]


def test_every_transmission_cut_of_the_robot_templates_is_verified():
    from cppr_fab.fabrication.verify import transmission_planes

    segs = [s for s in _robot_segments() if s.pattern is not None]
    assert segs, "a robot template carries a transmission"
    for s in segs:
        d = s.resolved.design
        m = build_meshes(d)
        for which in ("outer", "inner"):
            v = verify_tube(d, which, getattr(m, which))
            assert v.holds, v.problems
            zs, k, _ = transmission_planes(d, which)
            assert v.transmission["planes"] == len(zs) == 3 * s.pattern.n  # every cut lies in the tube
            assert set(k.tolist()) == set(range(s.pattern.n))
            w = v.transmission["worst"]
            assert 0 <= w["deviation"] <= w["bound"]


@pytest.mark.parametrize("change", ["turned", "shifted", "deeper"])
def test_a_wrong_transmission_cut_fails_verification(change):
    import dataclasses

    s = next(s for s in _robot_segments() if s.pattern is not None)
    d, pat = s.resolved.design, s.pattern
    bad = {"turned": dataclasses.replace(pat, step=pat.step + math.radians(10)),  # cut j turned by j·10°
           "shifted": dataclasses.replace(pat, s_start=pat.s_start + 0.2),
           "deeper": dataclasses.replace(pat, g_outer=pat.g_outer * 1.02, g_inner=pat.g_inner * 1.02)}[change]
    wrong = dataclasses.replace(d, extras={**d.extras, "transmission": bad})
    for which in ("outer", "inner"):
        v = verify_tube(d, which, tube_mesh(wrong, which))
        assert v.watertight and v.bodies == 1 and not v.holds
        assert all(p.startswith("transmission cut") for p in v.problems), v.problems

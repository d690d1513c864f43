"""Pictures of the parts and the print section of report.md.

The projection is checked on a unit cube, whose orthographic silhouette area from a view e is
|e_x| + |e_y| + |e_z| (each visible face projects to its area times |n · e|); the picture's bytes
are deterministic; the painting order is held, point by point, to the front-most face by exact
depth; the print section shows what report.json says, with the filament mass from
the built-in density.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from cppr_fab.app.cli import main
from cppr_fab.app.design_file import load_design
from cppr_fab.model.design import resolve
from cppr_fab.report import parts
from cppr_fab.report.print_sheet import filament
from helpers import ROOT

ARC = ROOT / "templates" / "design3_hexagon_arc160.json"


def _cube():
    v = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
    # outward, counter-clockwise seen from outside (index = 4x + 2y + z)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    f = np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))])
    return v, f


def _area(tri2):
    a, b, c = tri2[:, 0], tri2[:, 1], tri2[:, 2]
    return 0.5 * np.abs((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))


def test_projection_of_a_cube():
    v, f = _cube()
    screen, order, depth = parts.project(v[f])
    e = parts._EYE / np.linalg.norm(parts._EYE)
    assert len(order) == 6  # three faces, two triangles each, turned toward the viewer
    assert _area(screen).sum() == pytest.approx(np.abs(e).sum(), rel=1e-12)
    assert np.all(np.diff(depth) >= 0)  # painted far to near


def test_shading_is_lambert_with_an_ambient_floor():
    light = parts._LIGHT / np.linalg.norm(parts._LIGHT)
    # a triangle facing the light and one facing away
    n1 = light
    t1 = np.cross(n1, [1.0, 0, 0])
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(n1, t1)
    tri = np.array([[np.zeros(3), t1, t2], [np.zeros(3), t2, t1]])
    c = parts.shade(tri, np.array([1.0, 1.0, 1.0]))
    assert c[0] == pytest.approx([1.0] * 3) and c[1] == pytest.approx([parts._AMBIENT] * 3)


def test_picture_is_deterministic_and_sized():
    d = resolve(load_design(ARC)).design
    m = parts.picture_meshes(d)
    a = parts.figure_parts(d, m)
    assert a == parts.figure_parts(d, m)
    assert a[:8] == b"\x89PNG\r\n\x1a\n"
    w, h = int.from_bytes(a[16:20], "big"), int.from_bytes(a[20:24], "big")
    assert (w, h) == (1300, 600)


@pytest.mark.parametrize("name", ["design3_hexagon_arc160", "table1_nitinol"])
def test_picture_meshes_are_the_parts_coarser(name):
    """Same bounding boxes within the picture's chord error; a circle gets far fewer triangles (a
    hexagon is exact at any chord, so its count stays): chord 0.03 mm against 0.005 mm on Table I."""
    from cppr_fab.fabrication.meshes import build_meshes

    d = resolve(load_design(ROOT / "templates" / f"{name}.json")).design
    m, fine = parts.picture_meshes(d), build_meshes(d)
    chord = parts.PICTURE_CHORD_WALLS * min(d.outer.wall, d.inner.wall)
    for t in ("outer", "inner"):
        bf, bc = np.asarray(getattr(fine, t).bounds), np.asarray(getattr(m, t).bounds)
        assert np.abs(bf - bc).max() <= chord + 1e-9
        coarse, full = len(getattr(m, t).faces), len(getattr(fine, t).faces)
        assert coarse < 0.6 * full if d.shape == "circle" else coarse <= full


def test_picture_draws_the_print_meshes_while_small_and_rebuilds_big_ones(monkeypatch):
    """Under the bound the picture is of the print meshes themselves (the same objects); over it,
    the tubes are rebuilt at the coarse chord (Table I's circles: fewer triangles than printed)."""
    from cppr_fab.fabrication.meshes import build_meshes

    d = resolve(load_design(ROOT / "templates" / "table1_nitinol.json")).design
    fine = build_meshes(d)
    total = len(fine.outer.faces) + len(fine.inner.faces)
    assert total <= parts.PICTURE_MAX_TRIANGLES
    assert parts.picture_meshes(d, fine) is fine
    monkeypatch.setattr(parts, "PICTURE_MAX_TRIANGLES", total - 1)
    coarse = parts.picture_meshes(d, fine)
    assert coarse is not fine and len(coarse.outer.faces) + len(coarse.inner.faces) < 0.6 * total
    assert parts.figure_parts(d, fine) == parts.figure_parts(d, coarse)  # over the bound: the same picture
    monkeypatch.setattr(parts, "PICTURE_MAX_TRIANGLES", total)
    assert parts.figure_parts(d, fine) != parts.figure_parts(d, coarse)  # the print meshes' own picture


def _hits(screen: np.ndarray, pts: np.ndarray, depth: np.ndarray | None = None):
    """For each point, the index (into ``screen``) of the triangle covering it that is front-most
    by exact depth at the point (``depth``: per-vertex depths), or painted last (None); −1: none."""
    best = np.full(len(pts), -np.inf)
    who = np.full(len(pts), -1)
    for k in range(0, len(screen), 2000):
        a, b, c = screen[k:k + 2000, 0], screen[k:k + 2000, 1], screen[k:k + 2000, 2]
        v0, v1 = b - a, c - a
        den = v0[:, 0] * v1[:, 1] - v0[:, 1] * v1[:, 0]
        ok = np.abs(den) > 1e-15
        den = np.where(ok, den, 1.0)[None]
        p = pts[:, None, :] - a[None]
        l1 = (p[..., 0] * v1[None, :, 1] - p[..., 1] * v1[None, :, 0]) / den
        l2 = (v0[None, :, 0] * p[..., 1] - v0[None, :, 1] * p[..., 0]) / den
        inside = (l1 >= 0) & (l2 >= 0) & (l1 + l2 <= 1) & ok[None]
        if depth is None:  # painter: the last triangle drawn over the point wins
            last = inside.shape[1] - 1 - inside[:, ::-1].argmax(axis=1)
            hit = inside.any(axis=1)
            who[hit] = k + last[hit]
            continue
        d = depth[k:k + 2000]
        z = d[None, :, 0] + l1 * (d[None, :, 1] - d[None, :, 0]) + l2 * (d[None, :, 2] - d[None, :, 0])
        z = np.where(inside, z, -np.inf)
        j = z.argmax(axis=1)
        zj = z[np.arange(len(pts)), j]
        nearer = zj > best
        best[nearer], who[nearer] = zj[nearer], k + j[nearer]
    return who


@pytest.mark.parametrize("name", ["table1_nitinol", "design5_hexagon_retroflexion"])
def test_painting_order_shows_the_front_most_face(name):
    """At 3 000 random points of the assembly picture (the print meshes, whose booleans leave long
    slivers), the face painted last is the one nearest the viewer by exact depth at that point
    (barycentric, computed here independently of the painter). Tube: always; face: all but 0.5 %
    (within one tube half the order is by mean depth, exact only for faces that do not interleave).
    Mean depth alone gets the tube wrong at some points, so the test can tell."""
    from cppr_fab.fabrication.meshes import build_meshes

    d = resolve(load_design(ROOT / "templates" / f"{name}.json")).design
    m = build_meshes(d)
    tris = [parts._plot_coords(np.asarray(x.vertices)[np.asarray(x.faces)]) for x in (m.outer, m.inner)]
    tube = np.concatenate([np.zeros(len(tris[0]), int), np.ones(len(tris[1]), int)])
    every = np.concatenate(tris)
    screen, order, _ = parts.project(every, parts.nested_layers(tris))
    e = parts._EYE / np.linalg.norm(parts._EYE)
    flat = screen.reshape(-1, 2)
    lo, hi = flat.min(axis=0), flat.max(axis=0)
    pts = lo + (hi - lo) * np.random.default_rng(1).random((3000, 2))
    truth = _hits(screen, pts, every[order] @ e)
    covered = truth >= 0
    assert covered.sum() > 500
    painted = _hits(screen, pts)
    assert np.array_equal(tube[order[painted[covered]]], tube[order[truth[covered]]])
    assert (painted[covered] != truth[covered]).sum() <= 0.005 * covered.sum()
    s_old, o_old, _ = parts.project(every)  # mean depth only
    old = _hits(s_old, pts)
    assert (tube[o_old[old[covered]]] != tube[order[truth[covered]]]).sum() > 0


def test_filament_figures():
    f = filament(12_345.0, 1.2)
    assert f == {"volume_mm3": 12_345.0, "volume_cm3": 12.345, "density_g_cm3": 1.2,
                 "mass_g": pytest.approx(14.814)}
    assert filament(1000.0, None)["mass_g"] is None
    with pytest.raises(ValueError):
        filament(float("nan"), 1.0)


def test_report_has_the_print_section_and_the_picture(tmp_path):
    assert main(["build", "--no-step", str(ARC), "-o", str(tmp_path), "-q"]) == 0
    folder = tmp_path / "design3_hexagon_arc160"
    report = json.loads((folder / "report.json").read_text())
    md = (folder / "report.md").read_text()
    assert "fig_parts.png" in report["files"] and (folder / "fig_parts.png").stat().st_size > 10_000
    section = md.split("## Printing")[1].split("\n## ")[0]
    assert "**lengthwise**" in section and "250 × 210 × 210 mm bed" in section
    assert "![Parts](fig_parts.png)" in section
    for t in ("outer", "inner"):
        tube = report["tubes"][t]
        fil = tube["filament"]
        assert fil["volume_mm3"] == tube["volume_mm3"]
        assert fil["mass_g"] == pytest.approx(fil["volume_cm3"] * 1.20)  # colorFabb nGen, 1.20 g/cm³
        bridges = tube["print_pose"]["bridging_notches"]
        row = next(ln for ln in section.splitlines() if ln.startswith(f"| {t} |"))
        assert (", ".join(map(str, bridges)) if bridges else "none") in row
        assert f"{fil['mass_g']:.4g}" in row

"""DXF flat patterns: audit, units, layers, read-back contours, seam handling, determinism."""

from __future__ import annotations

import io
import math

import ezdxf
import numpy as np
import pytest
from ezdxf.math import bulge_to_arc

import laser_fixtures as F
from cppr_fab.fabrication.laser import dxf_bytes, laser_job, laser_sheet

DESIGNS = {"table1": F.table1, "radial": F.radial, "square": lambda **k: F.polygon("square", **k),
           "hexagon": lambda **k: F.polygon("hexagon", **k)}

# Coordinates are written by ezdxf with 16 significant digits: read-back agrees to ~1e-14 mm;
# 1e-6 mm (the acceptance tolerance) leaves ample room and is 1/25 000 of the kerf.
TOL = 1e-6


def _read(data: bytes, r12: bool):
    return ezdxf.read(io.StringIO(data.decode("cp1252" if r12 else "utf-8")))


def _area_bulged(points) -> float:
    """Area of a closed polyline given as (x, y, bulge) tuples, using ezdxf's bulge_to_arc for the
    arc geometry (independent of cppr_fab's own bulge code): polygon area of the vertices plus
    each arc's circular segment."""
    n = len(points)
    area = 0.0
    for i in range(n):
        x0, y0, b = points[i]
        x1, y1, _ = points[(i + 1) % n]
        area += 0.5 * (x0 * y1 - x1 * y0)
        if b:
            _, start, end, radius = bulge_to_arc((x0, y0), (x1, y1), b)
            sweep = (end - start) % (2 * math.pi)
            seg = 0.5 * radius * radius * (sweep - math.sin(sweep))
            area += seg if b > 0 else -seg
    return area


def _area_plain(points) -> float:
    p = np.asarray(points, dtype=float)[:, :2]
    return 0.5 * float(np.dot(p[:, 0], np.roll(p[:, 1], -1)) - np.dot(np.roll(p[:, 0], -1), p[:, 1]))


def _cut_contours(doc, r12):
    msp = doc.modelspace()
    if r12:
        out = []
        for e in msp.query("POLYLINE[layer=='CUT']"):
            assert e.is_closed
            assert all(v.dxf.bulge == 0 for v in e.vertices)  # plain polyline: no bulges
            out.append([(p[0], p[1], 0.0) for p in e.points()])
        return out
    out = []
    for e in msp.query("LWPOLYLINE[layer=='CUT']"):
        assert e.closed
        out.append([tuple(p) for p in e.get_points("xyb")])
    return out


@pytest.mark.parametrize("r12", [False, True], ids=["R2010", "R12"])
@pytest.mark.parametrize("tube", ["outer", "inner"])
@pytest.mark.parametrize("name", list(DESIGNS))
def test_audit_units_layers(name, tube, r12):
    design = DESIGNS[name]()
    doc = _read(dxf_bytes(design, tube, r12=r12), r12)
    auditor = doc.audit()
    assert not auditor.has_errors, [str(e.message) for e in auditor.errors]
    assert doc.dxfversion == ("AC1009" if r12 else "AC1024")
    if not r12:
        assert doc.header["$INSUNITS"] == 4  # millimetres
    for layer in ("CUT", "MARK", "OUTLINE", "NOTE"):
        assert layer in doc.layers
    msp = doc.modelspace()
    note = " ".join(" ".join(t.dxf.text for t in msp.query("TEXT")).split())  # lines wrapped to the part
    assert all(t.dxf.layer == "NOTE" for t in msp.query("TEXT"))
    job = laser_job(design, tube)
    assert "millimetres" in note and design.name in note and f"{tube} tube" in note
    assert f"{job.circumference:.4f}" in note
    if job.section.shape == "circle":
        assert f"diameter {job.section.od:.4f} mm" in note and f"unwrap radius {job.section.od / 2:.4f}" in note
    assert "SEAM: psi = 0 deg" in note and "SEAM HANDLING: split" in note  # the default
    # by default every CUT contour stays inside the OUTLINE strip, so CAM that is not wrap-aware
    # cuts it right (the default is split: pieces meeting along the seam)
    for c in _cut_contours(doc, r12):
        ys = np.array([p[1] for p in c])
        assert ys.min() >= -TOL and ys.max() <= job.circumference + TOL
    # no arcs, circles or splines anywhere; R12 has no LWPOLYLINE either
    assert not msp.query("ARC CIRCLE SPLINE ELLIPSE")
    if r12:
        assert not msp.query("LWPOLYLINE")
    # the outline: the unwrapped tube [0, L] x [0, P], not cut
    (box,) = msp.query("POLYLINE[layer=='OUTLINE']" if r12 else "LWPOLYLINE[layer=='OUTLINE']")
    pts = np.array([(p[0], p[1]) for p in (box.points() if r12 else box.get_points("xy"))])
    assert pts.min(axis=0) == pytest.approx([0, 0], abs=TOL)
    assert pts.max(axis=0) == pytest.approx([job.length, job.circumference], abs=TOL)
    # marks: one LINE per job mark, axial, at the mark's Y
    lines = sorted((e.dxf.start.x, e.dxf.start.y, e.dxf.end.x, e.dxf.end.y) for e in msp.query("LINE[layer=='MARK']"))
    expect = sorted((m.x_start, m.y, m.x_end, m.y) for m in job.marks)
    assert len(lines) == len(expect)
    if expect:
        assert np.allclose(lines, expect, atol=TOL, rtol=0)


@pytest.mark.parametrize("tube", ["outer", "inner"])
@pytest.mark.parametrize("name", list(DESIGNS))
def test_cut_contours_are_the_notches(name, tube):
    design = DESIGNS[name]()
    sheet = laser_sheet(design)["tubes"][tube]["notches"]
    r = design.fabrication.laser["fillet_radius_mm"]
    design = DESIGNS[name](dxf_seam="extend")
    contours = _cut_contours(_read(dxf_bytes(design, tube), False), False)
    assert len(contours) == len(sheet)  # "extend": one closed contour per notch
    contours.sort(key=lambda c: min(p[0] for p in c))
    for c, row in zip(contours, sheet):
        p = np.array(c)
        # extents: the rounded rectangle's straight edges reach the rectangle's sides
        assert p[:, 0].min() == pytest.approx(row["x_start"], abs=TOL)
        assert p[:, 0].max() == pytest.approx(row["x_start"] + row["length"], abs=TOL)
        assert p[:, 1].min() == pytest.approx(row["y_centre"] - row["arc_removed"] / 2, abs=TOL)
        assert p[:, 1].max() == pytest.approx(row["y_centre"] + row["arc_removed"] / 2, abs=TOL)
        # area: h x arc minus the four fillets' (4 - pi) r^2 (positive: counter-clockwise)
        assert _area_bulged(c) == pytest.approx(row["length"] * row["arc_removed"] - (4 - math.pi) * r * r, abs=TOL)


@pytest.mark.parametrize("name", ["table1", "hexagon"])
def test_r12_contours_flattened_within_chord_tolerance(name):
    design = DESIGNS[name](dxf_seam="extend")  # one contour per notch, matched to the sheet
    s = design.fabrication.laser
    r, tol = s["fillet_radius_mm"], s["chord_tol_mm"]
    sheet = laser_sheet(design)["tubes"]["outer"]["notches"]
    contours = _cut_contours(_read(dxf_bytes(design, "outer", r12=True), True), True)
    contours.sort(key=lambda c: min(p[0] for p in c))
    for c, row in zip(contours, sheet):
        p = np.array(c)
        assert p[:, 0].min() == pytest.approx(row["x_start"], abs=TOL)
        assert p[:, 1].max() == pytest.approx(row["y_centre"] + row["arc_removed"] / 2, abs=TOL)
        exact = row["length"] * row["arc_removed"] - (4 - math.pi) * r * r
        # chords inscribed in the fillets: the area may only shrink, by at most chord length x
        # sagitta per chord, i.e. by at most (4 quarter arcs = 2 pi r) x tol
        deficit = exact - _area_plain(c)
        assert -TOL <= deficit <= 2 * math.pi * r * tol


def _seam_design(**kw):
    return F.table1(**kw)


def test_seam_extend_keeps_one_contour_past_the_seam():
    design = _seam_design(dxf_seam="extend")
    job = laser_job(design, "outer")
    P = job.circumference
    contours = _cut_contours(_read(dxf_bytes(design, "outer"), False), False)
    crossing = [c for c in contours if min(p[1] for p in c) < -TOL]
    assert len(crossing) == sum(n.crosses_seam for n in job.notches) == 5
    for c in crossing:  # centred on the seam: from -arc/2 to +arc/2, i.e. wrapping past Y = P
        ys = [p[1] for p in c]
        assert min(ys) == pytest.approx(-max(ys), abs=TOL)
        assert max(ys) - min(ys) < P


@pytest.mark.parametrize("seam_deg", [0.0, 33.0, 180.0, None])  # None: the seam inside a fillet
def test_seam_split_gives_closed_pieces_inside_the_strip(seam_deg):
    if seam_deg is None:
        # put the seam 0.02 mm (< the 0.05 mm fillet) inside the lower edge of outer notch 1
        job0 = laser_job(F.table1(), "outer")
        n0 = job0.notches[0]
        y_edge = n0.y_centre - n0.arc_removed / 2 + 0.02  # = -arc/2 + 0.02 with the seam at 0
        seam_deg = math.degrees(y_edge / 2.01) % 360
    design = F.table1(seam_angle_deg=seam_deg)  # split is the default
    job = laser_job(design, "outer")
    P = job.circumference
    r = design.fabrication.laser["fillet_radius_mm"]
    for r12 in (False, True):
        doc = _read(dxf_bytes(design, "outer", r12=r12), r12)
        assert not doc.audit().has_errors
        contours = _cut_contours(doc, r12)
        n_cross = sum(n.crosses_seam for n in job.notches)
        assert n_cross >= 1
        assert len(contours) == len(job.notches) + n_cross  # two pieces per crossing notch
        for n in job.notches:
            # pieces by axial position (a sliver inside a fillet does not reach x_start itself)
            mine = [c for c in contours
                    if n.x_start - TOL <= min(p[0] for p in c) < max(p[0] for p in c) <= n.x_start + n.length + TOL]
            assert len(mine) == (2 if n.crosses_seam else 1)
            exact = n.length * n.arc_removed - (4 - math.pi) * r * r
            area = sum((_area_plain if r12 else _area_bulged)(c) for c in mine)
            tol = 2 * math.pi * r * design.fabrication.laser["chord_tol_mm"] if r12 else TOL
            assert exact - tol - TOL <= area <= exact + TOL
            for c in mine:
                ys = np.array([p[1] for p in c])
                assert ys.min() >= -TOL and ys.max() <= P + TOL  # inside the strip
                if n.crosses_seam:  # each piece ends on the seam
                    assert ys.min() == pytest.approx(0, abs=TOL) or ys.max() == pytest.approx(P, abs=TOL)
        note = " ".join(" ".join(t.dxf.text for t in doc.modelspace().query("TEXT")).split())
        assert "SEAM HANDLING: split" in note


@pytest.mark.parametrize("r12", [False, True], ids=["R2010", "R12"])
@pytest.mark.parametrize("initial", [False, True])
def test_deterministic_and_option_restored(r12, initial):
    old = ezdxf.options.write_fixed_meta_data_for_testing
    try:
        ezdxf.options.write_fixed_meta_data_for_testing = initial
        a = dxf_bytes(F.table1(), "outer", r12=r12)
        assert ezdxf.options.write_fixed_meta_data_for_testing is initial
        b = dxf_bytes(F.table1(), "outer", r12=r12)
        assert a == b
    finally:
        ezdxf.options.write_fixed_meta_data_for_testing = old


def _note_cases():
    short = F.with_rows(F.table1(), F.TABLE1_ROWS[:1])
    return {**{k: f() for k, f in DESIGNS.items()}, "one-notch": short}


@pytest.mark.parametrize("r12", [False, True])
@pytest.mark.parametrize("name", ["table1", "square", "hexagon", "one-notch"])
def test_note_stays_within_the_part(name, r12):
    """LibreCAD zooms to the part and clips text past it: every NOTE line starts at X = 0 and ends
    before X = L, measured two ways — ezdxf's text extents (its DejaVu metrics) and the worst case
    of one text height per character — above the strip, and the wrapped lines hold the whole note."""
    from ezdxf import bbox

    from cppr_fab.fabrication.laser.dxf import _note

    design = _note_cases()[name]
    job = laser_job(design, "outer")
    doc = _read(dxf_bytes(design, "outer", r12=r12), r12)
    texts = list(doc.modelspace().query('TEXT[layer=="NOTE"]'))
    assert len(texts) > len(_note(job, r12))  # wrapped: the long lines became several
    for t in texts:
        h = t.dxf.height
        assert 0 < h <= 0.4 and t.dxf.insert.x == 0.0 and t.dxf.insert.y > job.circumference
        assert len(t.dxf.text) * h <= job.length + 1e-9, t.dxf.text  # one height per character
        ext = bbox.extents([t])
        assert ext.extmin.x >= -1e-9 and ext.extmax.x <= job.length, (t.dxf.text, ext.extmax.x, job.length)
    got = " ".join(" ".join(t.dxf.text for t in texts).split())
    assert got == " ".join(" ".join(_note(job, r12)).split())  # nothing lost or reordered
    if name == "one-notch":  # a ~10 mm part: 40 characters a line, the text made smaller to fit
        assert job.length < 16 and all(t.dxf.height < 0.4 for t in texts)

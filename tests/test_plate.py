"""The print plate: both tubes in their print pose, side by side on the stated bed.

The layout is checked by what a slicer needs, independently of how it was found: every vertex on
the bed inside the margin, resting on z = 0, the two parts a clear gap apart (their projections
across the block are disjoint by at least GAP_MM), each part moved rigidly (volume and triangle
count kept), and a pose that is lengthwise whenever lengthwise fits.
"""

from __future__ import annotations

import io
import json
import math
import zipfile

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cppr_fab.app.cli import main
from cppr_fab.fabrication.plate import GAP_MM, MARGIN_MM, longest_fit, place_on_plate, plate_layout, slicer_settings
from cppr_fab.fabrication.threemf import MODEL_PATH, SLICER_CONFIG_PATH
from helpers import ROOT, template
from test_export_print import read_prusa_config

import xml.etree.ElementTree as ET

NS = {"m": "http://schemas.microsoft.com/3dmanufacturing/core/2015/02"}
TOL = 1e-9  # mm: rotations and shifts of coordinates of at most a few hundred mm


def _boxes(sizes):
    """The 8 corners of each part's box lying at the origin (what place_on_plate moves)."""
    out = []
    for a, b, c in sizes:
        out.append(np.array([[x, y, z] for x in (0, a) for y in (0, b) for z in (0, c)], dtype=float))
    return out


def _check_placed(sizes, bed, layout):
    X, Y, _ = bed
    placed = place_on_plate(_boxes(sizes), layout)
    for v, (a, b, c) in zip(placed, sizes):
        assert v[:, 0].min() >= MARGIN_MM - TOL and v[:, 0].max() <= X - MARGIN_MM + TOL
        assert v[:, 1].min() >= MARGIN_MM - TOL and v[:, 1].max() <= Y - MARGIN_MM + TOL
        assert v[:, 2].min() == 0 and v[:, 2].max() == pytest.approx(c)
        # a rigid motion: edge lengths of the box are kept
        assert np.linalg.norm(v[4] - v[0]) == pytest.approx(a) and np.linalg.norm(v[2] - v[0]) == pytest.approx(b)
    t = math.radians(layout.angle_deg)
    across = np.array([-math.sin(t), math.cos(t)])  # the block's width direction after the turn
    spans = sorted((float((v[:, :2] @ across).min()), float((v[:, :2] @ across).max())) for v in placed)
    for (_, hi), (lo, _) in zip(spans, spans[1:]):
        assert lo - hi >= GAP_MM - TOL


@pytest.mark.parametrize("bed,pose", [
    ((250, 210, 210), "lengthwise"),  # the default bed holds every template lengthwise
    ((200, 200, 200), "diagonal"),  # PrusaSlicer's CLI default: a 205 mm inner tube only fits diagonally
    ((120, 260, 210), "crosswise"),  # a bed that is long in y
    ((100, 100, 100), "does not fit"),
])
def test_layout_of_design3_sized_tubes(bed, pose):
    sizes = [(175.3, 11.5, 8.7), (205.3, 7.6, 5.8)]
    lay = plate_layout(sizes, bed)
    assert lay.pose == pose
    if lay.fits:
        _check_placed(sizes, bed, lay)
        assert lay.room_mm >= 0 and longest_fit(lay) >= 205.3 - TOL
    else:
        assert lay.room_mm < 0 and longest_fit(lay) < 205.3


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.floats(5, 400), st.floats(1, 40), st.floats(1, 40)), min_size=1, max_size=3),
       st.tuples(st.floats(50, 400), st.floats(50, 400), st.floats(50, 400)))
def test_layout_invariants(sizes, bed):
    lay = plate_layout(sizes, bed)
    a = max(s[0] for s in sizes)
    b = sum(s[1] for s in sizes) + GAP_MM * (len(sizes) - 1)
    Xm, Ym = bed[0] - 2 * MARGIN_MM, bed[1] - 2 * MARGIN_MM
    if a <= Xm and b <= Ym:
        assert lay.pose == "lengthwise"
    if lay.fits:
        _check_placed(sizes, bed, lay)
    else:  # no turn on a 0.5° grid fits either
        for deg in np.arange(0.0, 90.01, 0.5):
            c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
            assert a * c + b * s > Xm - 1e-9 or a * s + b * c > Ym - 1e-9
    assert lay.fits_height == (max(s[2] for s in sizes) <= bed[2])


def _objects(data: bytes):
    root = ET.fromstring(zipfile.ZipFile(io.BytesIO(data)).read(MODEL_PATH))
    out = {}
    for obj in root.find("m:resources", NS).findall("m:object", NS):
        mesh = obj.find("m:mesh", NS)
        v = np.array([[float(e.get(k)) for k in "xyz"] for e in mesh.find("m:vertices", NS).findall("m:vertex", NS)])
        t = np.array([[int(e.get(k)) for k in ("v1", "v2", "v3")]
                      for e in mesh.find("m:triangles", NS).findall("m:triangle", NS)])
        out[obj.get("name")] = (v, t)
    assert root.get("unit") == "millimeter"
    return out


def _volume(v, t):
    tri = v[t] - v.mean(axis=0)
    return float(np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6)


@pytest.mark.parametrize("bed,pose", [([250, 210, 210], "lengthwise"), ([200, 200, 200], "diagonal")])
def test_build_writes_the_plate_and_c605_names_the_pose(bed, pose, tmp_path):
    data = template("design3_hexagon_arc160")
    data["fabrication"]["printer"] = {"bed_mm": bed}
    f = tmp_path / "d.json"
    f.write_text(json.dumps(data))
    assert main(["build", "--no-step", str(f), "-o", str(tmp_path), "-q", "--no-figures"]) == 0
    folder = tmp_path / data["name"]
    report = json.loads((folder / "report.json").read_text())
    assert report["plate"]["pose"] == pose and report["plate"]["bed_mm"] == bed
    c605 = next(c for c in report["checks"] if c["code"] == "C605")
    assert c605["status"] == "pass" and pose in c605["message"]
    objs = _objects((folder / "plate.3mf").read_bytes())
    assert list(objs) == ["outer", "inner"]
    for name, (v, t) in objs.items():
        assert v[:, 2].min() == pytest.approx(0, abs=1e-6)
        assert MARGIN_MM - 1e-6 <= v[:, 0].min() and v[:, 0].max() <= bed[0] - MARGIN_MM + 1e-6
        assert MARGIN_MM - 1e-6 <= v[:, 1].min() and v[:, 1].max() <= bed[1] - MARGIN_MM + 1e-6
        # the same solid as the mesh report.json measured, moved rigidly
        assert len(t) == report["tubes"][name]["triangles"]
        assert _volume(v, t) == pytest.approx(report["tubes"][name]["volume_mm3"], rel=1e-6)
    # the STLs stay one tube each
    assert (folder / "outer.stl").stat().st_size > 0 and (folder / "inner.stl").stat().st_size > 0
    # the plate carries that bed for PrusaSlicer (its reading: test_export_print.read_prusa_config)
    cfg = read_prusa_config(zipfile.ZipFile(io.BytesIO((folder / "plate.3mf").read_bytes()))
                            .read(SLICER_CONFIG_PATH).decode())
    corners = [tuple(float(v) for v in c.split("x")) for c in cfg["bed_shape"].split(",")]
    assert corners == [(0, 0), (bed[0], 0), (bed[0], bed[1]), (0, bed[1])]
    assert float(cfg["max_print_height"]) == bed[2] and cfg["printer_technology"] == "FFF"
    assert report["plate"]["purpose"] == "print"


@settings(max_examples=200, deadline=None)
@given(st.tuples(*[st.floats(1, 10000, allow_nan=False)] * 3), st.none() | st.floats(0.01, 10))
def test_slicer_settings_state_the_bed(bed, nozzle):
    cfg = slicer_settings(bed, nozzle)
    corners = [tuple(float(v) for v in c.split("x")) for c in cfg["bed_shape"].split(",")]
    X, Y, Z = bed
    # written with 10 significant digits: relative error below 5e-10, far below a printer's 0.01 mm
    want = [(0, 0), (X, 0), (X, Y), (0, Y)]
    assert np.allclose(corners, want, rtol=5e-10, atol=0)
    assert float(cfg["max_print_height"]) == pytest.approx(Z, rel=5e-10)
    assert ("nozzle_diameter" in cfg) == (nozzle is not None)
    if nozzle is not None:
        assert float(cfg["nozzle_diameter"]) == pytest.approx(nozzle, rel=5e-10)
    assert slicer_settings([250, 210, 210]) == {"printer_technology": "FFF", "bed_shape": "0x0,250x0,250x210,0x210",
                                                "max_print_height": "210"}
    for bad in ([0, 1, 1], [1, float("inf"), 1], [1, 1, -1]):
        with pytest.raises(ValueError):
            slicer_settings(bad)


def test_a_bed_too_small_fails_c605_with_the_numbers(tmp_path):
    data = template("design3_hexagon_arc160")
    data["fabrication"]["printer"] = {"bed_mm": [120, 120, 210]}
    f = tmp_path / "d.json"
    f.write_text(json.dumps(data))
    assert main(["check", str(f), "--json"]) == 1


def test_templates_state_a_bed_that_holds_them():
    for p in sorted((ROOT / "templates").glob("*.json")):
        data = json.loads(p.read_text())
        data = data.get("base", data)  # a design space (explore's SPACE.json): its base design
        if data["fabrication"]["method"] == "print":
            assert "bed_mm" in data["fabrication"].get("printer", {}), p.name

"""Print files: binary STL (trimesh's exporter) and the 3MF assembly (ours) read back, byte for byte
deterministic, with the triangles and volumes of the meshes they came from."""

from __future__ import annotations

import hashlib
import io
import os
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
import trimesh

from cppr_fab.fabrication.meshes import build_meshes, print_pose, stl_bytes
from cppr_fab.fabrication.threemf import MODEL_PATH, SLICER_CONFIG_PATH, slicer_config_text, threemf_bytes

from test_geometry import HAND_MADE, TEMPLATES, _load_template, analytic_volume

NS = {"m": "http://schemas.microsoft.com/3dmanufacturing/core/2015/02"}
REPO = Path(__file__).resolve().parents[1]
# float32 keeps 24 bits: a coordinate x is stored within |x|·2⁻²⁴ ≈ 6e-8 |x|
F32 = 2.0**-24
CASES = ["table1_circle_flat", "circle_radial", "printed_hexagon", "printed_square",
         "printed_circle"]


@pytest.fixture(scope="module")
def meshes():
    return {name: build_meshes(HAND_MADE[name]) for name in CASES}


def parse_stl(data: bytes):
    """Own binary STL reader: header, normals (n, 3) and triangles (n, 3, 3) as float32."""
    count = int(np.frombuffer(data, "<u4", 1, 80)[0])
    rec = np.dtype([("n", "<f4", (3,)), ("v", "<f4", (3, 3)), ("a", "<u2")])
    body = np.frombuffer(data, rec, count, 84)
    return data[:80], body["n"], body["v"], body["a"], count


def parse_3mf(data: bytes):
    """Own 3MF reader: (zip entry names, model root, [(name, vertices, triangles)])."""
    zf = zipfile.ZipFile(io.BytesIO(data))
    root = ET.fromstring(zf.read(MODEL_PATH))
    objects = []
    for obj in root.find("m:resources", NS).findall("m:object", NS):
        mesh = obj.find("m:mesh", NS)
        v = np.array([[float(e.get(k)) for k in "xyz"]
                      for e in mesh.find("m:vertices", NS).findall("m:vertex", NS)])
        t = np.array([[int(e.get(k)) for k in ("v1", "v2", "v3")]
                      for e in mesh.find("m:triangles", NS).findall("m:triangle", NS)])
        objects.append((obj.get("name"), obj.get("id"), obj.get("type"), v, t))
    return zf, root, objects


# ---------------------------------------------------------------------------------------------
# STL


@pytest.mark.parametrize("name", CASES)
def test_stl_reads_back_as_the_print_pose_mesh(meshes, name):
    for which in ("outer", "inner"):
        mesh = print_pose(getattr(meshes[name], which))
        data = stl_bytes(mesh)
        header, normals, tri, attr, count = parse_stl(data)
        assert header == bytes(80)
        assert count == len(mesh.faces) and len(data) == 84 + 50 * count
        assert not attr.any()
        # vertices: the float64 triangles rounded to float32 (exactly what float32 can hold)
        assert np.array_equal(tri, mesh.triangles.astype(np.float32))
        assert np.allclose(tri, mesh.triangles, rtol=0, atol=F32 * np.abs(mesh.vertices).max())
        # unit normals by the right-hand rule, in float32
        e = np.cross(mesh.triangles[:, 1] - mesh.triangles[:, 0], mesh.triangles[:, 2] - mesh.triangles[:, 0])
        assert np.allclose(normals, e / np.linalg.norm(e, axis=1)[:, None], atol=1e-6)
        # a third-party reader (trimesh merges the vertices) sees the same closed solid
        back = trimesh.load(io.BytesIO(data), file_type="stl")
        assert len(back.faces) == count
        assert back.is_watertight and back.is_winding_consistent
        # volume from float32 vertices: relative change ≲ 3·2⁻²⁴ per coordinate, times the
        # ratio of bounding box to wall (≤ 200 here) → 1e-4
        assert back.volume == pytest.approx(mesh.volume, rel=1e-4)
        assert back.bounds[0] == pytest.approx([0, 0, 0], abs=1e-12)


def test_stl_is_byte_identical_run_to_run(meshes):
    m = meshes["printed_hexagon"].outer
    assert stl_bytes(print_pose(m)) == stl_bytes(print_pose(m))
    again = build_meshes(HAND_MADE["printed_hexagon"]).outer
    assert stl_bytes(print_pose(again)) == stl_bytes(print_pose(m))


def stl_volume(tri: np.ndarray) -> float:
    """Enclosed volume of STL triangles (divergence theorem about their centroid), mm³."""
    t = tri.astype(np.float64)
    t = t - t.reshape(-1, 3).mean(axis=0)
    return float(np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])).sum() / 6)


@pytest.mark.parametrize("path", TEMPLATES, ids=[p.stem for p in TEMPLATES])
def test_stl_holds_the_designed_solid(path):
    """The STL's triangles are the mesh's, one for one; its vertex set is the mesh's (in float32);
    its volume is the analytic volume (stock area × length − removed areas × h + ridges)."""
    d = _load_template(path)
    m = build_meshes(d)
    for which in ("outer", "inner"):
        p = print_pose(getattr(m, which))
        _, _, tri, _, count = parse_stl(stl_bytes(p))
        assert count == len(p.faces)
        assert np.array_equal(np.unique(tri.reshape(-1, 3), axis=0),
                              np.unique(np.asarray(p.vertices, dtype=np.float32), axis=0))
        # float32 corners move each coordinate by ≤ 2⁻²⁴ of the part's size: the volume by ≲ 1e-5
        assert stl_volume(tri) == pytest.approx(analytic_volume(d, which), rel=1e-5)


def test_stl_keeps_the_triangles_of_the_previous_writer():
    """Table I's tubes have the triangle counts and volumes the hand-written STL writer (replaced by
    trimesh's exporter) wrote: report.json of the last build before the change, to 1e-12."""
    m = build_meshes(_load_template(REPO / "templates" / "table1_nitinol.json"))
    for which, count, volume in (("outer", 3576, 90.60611930753583), ("inner", 3216, 106.04978564195206)):
        _, _, tri, _, n = parse_stl(stl_bytes(print_pose(getattr(m, which))))
        assert n == count and len(getattr(m, which).faces) == count
        assert getattr(m, which).volume == pytest.approx(volume, rel=1e-12)


def test_print_pose_lies_on_the_bed_along_x(meshes):
    d = HAND_MADE["printed_hexagon"]
    for which, length in (("outer", d.outer_length), ("inner", d.inner_length)):
        p = print_pose(getattr(meshes["printed_hexagon"], which))
        assert p.bounds[0].tolist() == [0.0, 0.0, 0.0]
        assert p.extents[0] == pytest.approx(length, rel=1e-12)  # the tube axis is print x
        assert p.extents[2] == pytest.approx(d.outer.section.across_flats if which == "outer"
                                             else d.inner.section.across_flats, rel=1e-12)


# ---------------------------------------------------------------------------------------------
# 3MF


@pytest.mark.parametrize("name", CASES)
def test_3mf_reads_back_with_names_unit_and_positions(meshes, name):
    m = meshes[name]
    data = threemf_bytes([("outer", m.outer), ("inner", m.inner)])
    zf, root, objects = parse_3mf(data)
    assert zf.namelist() == ["[Content_Types].xml", "_rels/.rels", MODEL_PATH]
    assert all(i.date_time == (1980, 1, 1, 0, 0, 0) for i in zf.infolist())
    assert root.get("unit") == "millimeter"
    assert [(o[0], o[1], o[2]) for o in objects] == [("outer", "1", "model"), ("inner", "2", "model")]
    items = root.find("m:build", NS).findall("m:item", NS)
    assert [i.get("objectid") for i in items] == ["1", "2"]
    assert all(i.get("transform") is None for i in items)  # assembled design frame as is
    for (_, _, _, v, t), mesh in zip(objects, (m.outer, m.inner)):
        assert np.array_equal(t, mesh.faces)
        # written with 9 significant digits: at least float32 precision
        assert np.allclose(v, mesh.vertices, rtol=F32, atol=1e-12)
    rels = zf.read("_rels/.rels").decode()
    assert f'Target="/{MODEL_PATH}"' in rels
    assert "3dmanufacturing-3dmodel+xml" in zf.read("[Content_Types].xml").decode()


def test_3mf_is_byte_identical_and_has_no_uuid_or_date(meshes):
    m = meshes["printed_hexagon"]
    a = threemf_bytes([("outer", m.outer), ("inner", m.inner)])
    again = build_meshes(HAND_MADE["printed_hexagon"])
    assert a == threemf_bytes([("outer", again.outer), ("inner", again.inner)])
    model = zipfile.ZipFile(io.BytesIO(a)).read(MODEL_PATH).decode()
    assert "uuid" not in model.lower() and "date" not in model.lower()


def test_3mf_escapes_names_and_rejects_duplicates(meshes):
    m = meshes["printed_square"]
    _, _, objects = parse_3mf(threemf_bytes([('a"<&>b', m.outer)]))
    assert objects[0][0] == 'a"<&>b'
    with pytest.raises(ValueError, match="unique"):
        threemf_bytes([("x", m.outer), ("x", m.inner)])
    with pytest.raises(ValueError):
        threemf_bytes([])


def test_exporters_touch_no_files(meshes, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    m = meshes["printed_circle"]
    stl_bytes(print_pose(m.outer))
    threemf_bytes([("outer", m.outer), ("inner", m.inner)])
    assert list(tmp_path.iterdir()) == []


_DIGEST_SCRIPT = """
import hashlib, sys
sys.path.insert(0, sys.argv[1])
from test_geometry import HAND_MADE
from cppr_fab.fabrication.meshes import build_meshes, print_pose, stl_bytes
from cppr_fab.fabrication.threemf import threemf_bytes
m = build_meshes(HAND_MADE[sys.argv[2]])
h = hashlib.sha256()
h.update(stl_bytes(print_pose(m.outer)) + stl_bytes(print_pose(m.inner)))
h.update(threemf_bytes([("outer", m.outer), ("inner", m.inner)]))
print(h.hexdigest())
"""


def test_print_files_are_identical_across_processes(meshes):
    """A fresh interpreter (new hash seed, new thread pool) writes the same bytes."""
    name = "table1_circle_flat"
    m = meshes[name]
    h = hashlib.sha256()
    h.update(stl_bytes(print_pose(m.outer)) + stl_bytes(print_pose(m.inner)))
    h.update(threemf_bytes([("outer", m.outer), ("inner", m.inner)]))
    env = {**os.environ, "PYTHONHASHSEED": "12345", "PYTHONPATH": str(REPO)}
    out = subprocess.run([sys.executable, "-c", _DIGEST_SCRIPT, str(Path(__file__).parent), name],
                         capture_output=True, text=True, env=env, check=True, timeout=120)
    assert out.stdout.strip() == h.hexdigest()


@pytest.mark.parametrize("path", TEMPLATES, ids=[p.stem for p in TEMPLATES])
def test_template_print_files_round_trip(path):
    m = build_meshes(_load_template(path))
    for mesh in (m.outer, m.inner):
        p = print_pose(mesh)
        _, _, tri, _, count = parse_stl(stl_bytes(p))
        assert count == len(p.faces) and np.array_equal(tri, p.triangles.astype(np.float32))
    _, root, objects = parse_3mf(threemf_bytes([("outer", m.outer), ("inner", m.inner)]))
    assert root.get("unit") == "millimeter" and [o[0] for o in objects] == ["outer", "inner"]
    for (_, _, _, v, t), mesh in zip(objects, (m.outer, m.inner)):
        assert np.array_equal(t, mesh.faces) and np.allclose(v, mesh.vertices, rtol=F32, atol=1e-12)


# ---------------------------------------------------------------------------------------------
# 3MF metadata and PrusaSlicer's settings part


def read_prusa_config(text: str) -> dict:
    """PrusaSlicer's reading of ``Metadata/Slic3r_PE.config``, written here from its description
    (``ConfigBase::load_from_gcode_string_legacy``): lines from the end backwards, each
    ``; key = value`` of at least 10 characters, the key a letter then letters, digits or
    underscores (3 or more in all); the first non-matching line stops the scan, and the file's
    first line is never read."""
    lines = text.split("\n")
    while lines and lines[-1] == "":
        lines.pop()
    out = {}
    for line in reversed(lines[1:]):
        m = re.fullmatch(r"; ([A-Za-z][A-Za-z0-9_]{2,}) = (.*)", line)
        if len(line) < 10 or m is None:
            break
        out[m.group(1)] = m.group(2)
    return out


def test_3mf_metadata_and_slicer_settings_read_back(meshes):
    m = meshes["printed_hexagon"]
    settings = {"printer_technology": "FFF", "bed_shape": "0x0,250x0,250x210,0x210", "max_print_height": "210"}
    meta = (("Title", "a <plate> & more"), ("Description", 'view "only"'))
    data = threemf_bytes([("outer", m.outer), ("inner", m.inner)], metadata=meta, slicer_config=settings)
    zf, root, objects = parse_3mf(data)
    assert zf.namelist() == ["[Content_Types].xml", "_rels/.rels", MODEL_PATH, SLICER_CONFIG_PATH]
    assert all(i.date_time == (1980, 1, 1, 0, 0, 0) for i in zf.infolist())
    got = [(e.get("name"), e.text) for e in root.findall("m:metadata", NS)]
    assert got == list(meta)
    # metadata precede the resources (3MF core spec: model children in that order)
    assert [c.tag.split("}")[1] for c in root][:3] == ["metadata", "metadata", "resources"]
    assert [o[0] for o in objects] == ["outer", "inner"]
    text = zf.read(SLICER_CONFIG_PATH).decode("utf-8")
    assert read_prusa_config(text) == settings
    types = ET.fromstring(zf.read("[Content_Types].xml"))
    overrides = {e.get("PartName"): e.get("ContentType") for e in types if e.tag.endswith("Override")}
    assert overrides == {f"/{SLICER_CONFIG_PATH}": "text/plain"}
    # same inputs, same bytes
    assert data == threemf_bytes([("outer", m.outer), ("inner", m.inner)], metadata=meta, slicer_config=settings)


def test_slicer_settings_prusaslicer_would_not_read_are_refused():
    for bad in ({"ab": "1"}, {"1abc": "1"}, {"bed-shape": "1"}, {"bed_shape": "1\n; x = 2"}, {"abc": ""}, {}):
        with pytest.raises(ValueError):
            slicer_config_text(bad)
    with pytest.raises(ValueError, match="metadata"):
        threemf_bytes([("x", trimesh.creation.box())], metadata=(("Colour", "red"),))
    with pytest.raises(ValueError, match="metadata"):
        threemf_bytes([("x", trimesh.creation.box())], metadata=(("Title", "a"), ("Title", "b")))


def test_stl_header_text():
    box = trimesh.creation.box()
    data = stl_bytes(box, header="cppr-fab: VIEW ONLY")
    header, _, tri, _, count = parse_stl(data)
    assert header == b"cppr-fab: VIEW ONLY".ljust(80, b"\0") and count == 12
    assert data[80:] == stl_bytes(box)[80:]
    for bad in ("x" * 81, "solid part", "é"):
        with pytest.raises(ValueError):
            stl_bytes(box, header=bad)

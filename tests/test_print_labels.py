"""A laser design's STL/3MF are for viewing, not printing (issue 18 item 6), and every file says
so where a user looks: the build's progress line, report.md, report.json, the STL header and the
3MF's Title/Description metadata. A printed design's files say they are to be printed."""

from __future__ import annotations

import contextlib
import io
import json
import xml.etree.ElementTree as ET
import zipfile

import pytest

from cppr_fab.app.cli import main
from cppr_fab.fabrication.threemf import MODEL_PATH
from helpers import ROOT

NS = {"m": "http://schemas.microsoft.com/3dmanufacturing/core/2015/02"}


def _metadata(path) -> dict:
    root = ET.fromstring(zipfile.ZipFile(io.BytesIO(path.read_bytes())).read(MODEL_PATH))
    return {e.get("name"): e.text for e in root.findall("m:metadata", NS)}


@pytest.fixture(scope="module")
def builds(tmp_path_factory):
    out = tmp_path_factory.mktemp("out")
    logs = {}
    for name in ("table1_nitinol", "design3_hexagon_arc160"):
        err = io.StringIO()
        # the progress line is what is read: asked for, stderr not being a terminal
        with contextlib.redirect_stderr(err), pytest.MonkeyPatch.context() as mp:
            mp.setenv("CPPR_FAB_PROGRESS", "1")
            assert main(["build", "--no-step", str(ROOT / "templates" / f"{name}.json"), "-o", str(out), "--no-figures"]) == 0
        logs[name] = err.getvalue()
    return out, logs


def test_a_laser_designs_meshes_say_they_are_for_viewing(builds):
    out, logs = builds
    folder = out / "table1_nitinol"
    assert ("writing print files (STL/3MF) for viewing only: a laser design is cut by outer.nc, inner.nc, not printed"
            in logs["table1_nitinol"])
    md = (folder / "report.md").read_text()
    assert "**for viewing, not printing**" in md and "`outer.nc`" in md
    assert json.loads((folder / "report.json").read_text())["plate"]["purpose"] == "view"
    for tube in ("outer", "inner"):
        header = (folder / f"{tube}.stl").read_bytes()[:80]
        assert b"VIEW ONLY" in header and f"{tube}.nc".encode() in header
    for name in ("assembly.3mf", "plate.3mf"):
        meta = _metadata(folder / name)
        assert meta["Title"].startswith("table1_nitinol") and meta["Title"].endswith("(view only)")
        # the walls named as the design states them (0.16 mm outer, 0.15 mm inner)
        assert meta["Description"].startswith("View only, not for printing")
        assert "0.16 mm (outer) and 0.15 mm (inner) walls" in meta["Description"]


def test_a_printed_designs_files_say_they_are_to_print(builds):
    out, logs = builds
    folder = out / "design3_hexagon_arc160"
    assert "writing print files\n" in logs["design3_hexagon_arc160"] and "viewing" not in logs["design3_hexagon_arc160"]
    assert "for viewing, not printing" not in (folder / "report.md").read_text()
    assert json.loads((folder / "report.json").read_text())["plate"]["purpose"] == "print"
    assert b"VIEW ONLY" not in (folder / "outer.stl").read_bytes()[:80]
    meta = _metadata(folder / "plate.3mf")
    assert meta["Title"] == "design3_hexagon_arc160: print plate"
    assert "250 x 210 x 210 mm bed" in meta["Description"]
    assert "view" not in _metadata(folder / "assembly.3mf")["Title"]

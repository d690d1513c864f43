"""A real slicer (PrusaSlicer's CLI) accepts the print files and turns them into G-code.

PrusaSlicer runs headless for these actions (no display, no xvfb): ``--info`` reports each
object's facet count, volume and whether it is manifold, ``--export-gcode`` slices with the
built-in default FFF profile (0.4 mm nozzle). ``--datadir`` points at an empty folder so no user
profile is read or written. Without the binary the test skips, except in CI (``CI=true``), where
it fails: CI must install the Debian package ``prusa-slicer``.

Printed designs only: the nitinol pair (0.15 mm walls, far below a 0.4 mm nozzle) is rejected
standing upright ("no extrusions in the first layer") and is meant for the laser anyway.

The plate (``plate.3mf``) of every printed template carries the bed the design states
(``Metadata/Slic3r_PE.config``) and is sliced with no bed option on the command line, with
``--dont-arrange``, so the slicer keeps the parts where the plate put them: the G-code's own
settings block must name the design's bed and height, and the extrusions lie inside that bed and
around the parts' own footprint (PrusaSlicer would centre or re-arrange them otherwise). One plate
is also laid out for a 200 × 200 mm bed, where Design 3's 205 mm inner tube only fits diagonally.
The built ``plate.3mf`` of Design 3 (250 × 210 mm bed; the parts reach x = 234 mm) is sliced as a
user would (no option, PrusaSlicer arranges) and, as the control, with its settings part taken out:
then PrusaSlicer falls back to its 200 × 200 mm default bed, where it cannot arrange the parts, or,
told not to arrange, extrudes off that bed with exit status 0 (what the settings part prevents).
"""

from __future__ import annotations

import io
import os
import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

from cppr_fab.app.cli import main
from cppr_fab.fabrication.meshes import build_meshes, print_pose, stl_bytes
from cppr_fab.fabrication.threemf import SLICER_CONFIG_PATH, threemf_bytes
from cppr_fab.fabrication.placement import backbones_down
from cppr_fab.fabrication.plate import MARGIN_MM, plate_parts, slicer_settings

from test_geometry import HAND_MADE, TEMPLATES, _load_template

SLICER = os.environ.get("PRUSA_SLICER") or shutil.which("prusa-slicer")


@pytest.fixture(scope="module")
def slicer():
    if SLICER is None:
        if os.environ.get("CI") == "true":
            pytest.fail("prusa-slicer not found: CI must install the Debian package prusa-slicer")
        pytest.skip("prusa-slicer not installed (apt-get install prusa-slicer)")
    return SLICER


def run(slicer: str, tmp: Path, *args: str) -> subprocess.CompletedProcess:
    cmd = [slicer, "--datadir", str(tmp / "slicer-config"), "--loglevel", "1", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=tmp)


def info(slicer: str, tmp: Path, *paths: Path) -> list[dict]:
    """``--info`` blocks, one per object: {facets, manifold, volume}."""
    out = run(slicer, tmp, "--info", *map(str, paths))
    assert out.returncode == 0, out.stderr
    blocks = []
    for block in re.split(r"^\[.*\]$", out.stdout, flags=re.M)[1:]:
        kv = dict(re.findall(r"^(\w+) = +(.*)$", block, flags=re.M))
        blocks.append({"facets": int(kv["number_of_facets"]), "manifold": kv["manifold"],
                       "volume": float(kv["volume"])})
    return blocks


def bed_options(design) -> list[str]:
    """The design's build volume (fabrication.printer.bed_mm; the schema's default otherwise)."""
    x, y, z = design.fabrication.printer.get("bed_mm", (250, 210, 210))
    return ["--bed-shape", f"0x0,{x:g}x0,{x:g}x{y:g},0x{y:g}", "--max-print-height", f"{z:g}"]


def slice_all(slicer: str, tmp: Path, paths: list[Path], design) -> None:
    """Slice each file to G-code (the runs in parallel: each is one single-threaded-ish process)."""
    procs = []
    for path in paths:
        gcode = tmp / (path.stem + ".gcode")
        cmd = [slicer, "--datadir", str(tmp / "slicer-config"), "--loglevel", "1",
               *bed_options(design), "--export-gcode", "--output", str(gcode), str(path)]
        procs.append((gcode, subprocess.Popen(cmd, cwd=tmp, stdout=subprocess.PIPE,
                                              stderr=subprocess.STDOUT, text=True)))
    for gcode, proc in procs:
        out, _ = proc.communicate(timeout=120)
        assert proc.returncode == 0, out
        text = gcode.read_text()
        assert re.search(r"^G1 X[-\d.]+ Y[-\d.]+ E[\d.]+", text, flags=re.M)  # extruding moves
        assert "; filament used [mm]" in text  # PrusaSlicer's summary footer


DESIGNS = {
    "printed_hexagon": lambda: HAND_MADE["printed_hexagon"],
    "printed_circle_radial": lambda: HAND_MADE["printed_circle_radial"],
    # one shipped template: the paper's Design 3 (slicing a 200 mm tube upright takes seconds)
    **{f"template_{p.stem}": (lambda p=p: _load_template(p))
       for p in TEMPLATES if p.stem == "design3_hexagon_arc160"},
}


@pytest.mark.parametrize("name", sorted(DESIGNS))
def test_prusa_slicer_accepts_the_print_files(slicer, tmp_path, name):
    design = DESIGNS[name]()
    m = build_meshes(design)
    files = {}
    for which in ("outer", "inner"):
        files[which] = tmp_path / f"{which}.stl"
        files[which].write_bytes(stl_bytes(print_pose(getattr(m, which))))
    asm = tmp_path / "assembly.3mf"
    asm.write_bytes(threemf_bytes([("outer", m.outer), ("inner", m.inner)]))

    # one --info call for all three files: outer.stl, inner.stl, then the 3MF's two objects
    reps = info(slicer, tmp_path, files["outer"], files["inner"], asm)
    expect = [m.outer, m.inner, m.outer, m.inner]
    assert [r["facets"] for r in reps] == [len(e.faces) for e in expect]
    assert all(r["manifold"] == "yes" for r in reps)
    for rep, mesh in zip(reps, expect):
        # the slicer's volume from float32 vertices (printed with 6 decimals)
        assert rep["volume"] == pytest.approx(mesh.volume, rel=1e-4)
    slice_all(slicer, tmp_path, [files["outer"], files["inner"], asm], design)


def _plate(design, bed):
    m = build_meshes(design)
    posed = [(t, print_pose(getattr(m, t), flip=backbones_down(design, t))) for t in ("outer", "inner")]
    return plate_parts(posed, bed)


PLATES = {p.stem: (lambda p=p: _load_template(p)) for p in TEMPLATES if '"print"' in p.read_text()}


def test_every_printed_template_has_a_plate_case():
    assert len(PLATES) == 5  # Designs 1, 2, 3, 5 and 6


@pytest.mark.parametrize("name,bed", [*((n, None) for n in sorted(PLATES)),
                                      ("design3_hexagon_arc160", (200.0, 200.0, 200.0))],
                         ids=[*sorted(PLATES), "design3_on_200x200"])
def test_prusa_slicer_slices_the_plate_where_it_lies(slicer, tmp_path, name, bed):
    design = PLATES[name]()
    bed = tuple(design.fabrication.printer.get("bed_mm", (250, 210, 210))) if bed is None else bed
    layout, parts = _plate(design, bed)
    assert layout.fits and layout.fits_height, layout
    if bed == (200.0, 200.0, 200.0):
        assert layout.pose == "diagonal"
    path = tmp_path / "plate.3mf"
    path.write_bytes(threemf_bytes(parts, slicer_config=slicer_settings(bed)))
    gcode = tmp_path / "plate.gcode"
    x, y, z = bed
    # no bed on the command line: the plate's own settings give it
    out = run(slicer, tmp_path, "--dont-arrange", "--export-gcode", "--output", str(gcode), str(path))
    assert out.returncode == 0, out.stdout + out.stderr
    assert not re.search(r"outside|arrang", out.stdout + out.stderr, flags=re.I), out.stdout + out.stderr
    text = gcode.read_text()
    assert gcode_bed(text) == ((0, 0), (x, 0), (x, y), (0, y)) and gcode_height(text) == z
    moves = extrusions(text)
    assert len(moves) > 100
    # on the bed, and where the plate put the parts: every extrusion (parts, skirt) within the
    # parts' footprint grown by the margin that was left for the skirt
    lo = np.min([p.vertices[:, :2].min(axis=0) for _, p in parts], axis=0)
    hi = np.max([p.vertices[:, :2].max(axis=0) for _, p in parts], axis=0)
    assert np.all(moves >= 0) and np.all(moves <= (x, y))
    assert np.all(moves >= lo - MARGIN_MM) and np.all(moves <= hi + MARGIN_MM)
    # and each part is really printed where it lies: many extrusions within 1 mm of its vertices,
    # along its whole length (both of its ends)
    from scipy.spatial import cKDTree

    for _, part in parts:
        xy = part.vertices[:, :2]
        near = moves[cKDTree(xy).query(moves)[0] <= 1.0]
        assert len(near) > 50
        ends = xy[[np.argmin(xy @ _axis(layout)), np.argmax(xy @ _axis(layout))]]
        assert np.all(cKDTree(near).query(ends)[0] <= 3.0)


def extrusions(gcode: str) -> np.ndarray:
    """(x, y) of every extruding G1 move, mm."""
    return np.array([(float(a), float(b)) for a, b in
                     re.findall(r"^G1 X([-\d.]+) Y([-\d.]+) E[\d.]+", gcode, flags=re.M)])


def gcode_bed(gcode: str) -> tuple:
    """The bed PrusaSlicer sliced on: its settings block's ``; bed_shape = XxY,…`` corners (mm)."""
    (shape,) = re.findall(r"^; bed_shape = (.*)$", gcode, flags=re.M)
    return tuple(tuple(float(v) for v in corner.split("x")) for corner in shape.split(","))


def gcode_height(gcode: str) -> float:
    (h,) = re.findall(r"^; max_print_height = (.*)$", gcode, flags=re.M)
    return float(h)


def _without_settings(data: bytes) -> bytes:
    """The same package with PrusaSlicer's settings part left out."""
    src = zipfile.ZipFile(io.BytesIO(data))
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as out:
        for info in src.infolist():
            if info.filename != SLICER_CONFIG_PATH:
                out.writestr(info, src.read(info))
    return buf.getvalue()


PRUSA_DEFAULT_BED = ((0, 0), (200, 0), (200, 200), (0, 200))  # PrusaSlicer's built-in FFF printer


def test_prusa_slicer_takes_the_bed_from_the_built_plate(slicer, tmp_path):
    """The build's own plate.3mf of Design 3 (bed 250 × 210 × 210 mm, parts out to x ≈ 234 mm):
    sliced as it is, PrusaSlicer takes the design's bed; without the settings part it is on its
    200 × 200 mm default bed and the same parts do not fit (the control)."""
    name = "design3_hexagon_arc160"
    assert main(["build", "--no-step", str(next(p for p in TEMPLATES if p.stem == name)), "-o", str(tmp_path / "out"),
                 "--no-figures", "-q"]) == 0
    built = (tmp_path / "out" / name / "plate.3mf").read_bytes()
    x, y, z = _load_template(next(p for p in TEMPLATES if p.stem == name)).fabrication.printer["bed_mm"]
    assert (x, y, z) == (250, 210, 210)
    (tmp_path / "bare.3mf").write_bytes(_without_settings(built))
    (tmp_path / "plate.3mf").write_bytes(built)

    # as a user slices it: no option at all (PrusaSlicer arranges the parts on the bed it has)
    out = run(slicer, tmp_path, "--export-gcode", "--output", "plate.gcode", "plate.3mf")
    assert out.returncode == 0, out.stdout + out.stderr
    text = (tmp_path / "plate.gcode").read_text()
    assert gcode_bed(text) == ((0, 0), (x, 0), (x, y), (0, y)) and gcode_height(text) == z
    moves = extrusions(text)
    assert np.all(moves >= 0) and np.all(moves <= (x, y))
    assert moves[:, 0].max() > 200.0  # the plate is bigger than PrusaSlicer's default bed
    # kept where the plate put them: the same file with --dont-arrange extrudes to the same extent
    out = run(slicer, tmp_path, "--dont-arrange", "--export-gcode", "--output", "kept.gcode", "plate.3mf")
    assert out.returncode == 0, out.stdout + out.stderr
    kept = extrusions((tmp_path / "kept.gcode").read_text())
    assert gcode_bed((tmp_path / "kept.gcode").read_text()) == gcode_bed(text)
    assert np.all(kept >= 0) and np.all(kept <= (x, y)) and kept[:, 0].max() > 200.0

    # control: without the settings part the default bed is used and the parts do not fit it
    out = run(slicer, tmp_path, "--export-gcode", "--output", "bare.gcode", "bare.3mf")
    assert out.returncode != 0 and re.search(r"could not fit", out.stdout + out.stderr), out.stdout + out.stderr
    out = run(slicer, tmp_path, "--dont-arrange", "--export-gcode", "--output", "bare.gcode", "bare.3mf")
    assert out.returncode == 0, out.stdout + out.stderr  # PrusaSlicer's CLI slices off its bed silently
    bare = (tmp_path / "bare.gcode").read_text()
    assert gcode_bed(bare) == PRUSA_DEFAULT_BED and gcode_height(bare) == 200.0
    assert extrusions(bare)[:, 0].max() > 200.0


def _axis(layout) -> np.ndarray:
    t = np.radians(layout.angle_deg)
    return np.array([np.cos(t), np.sin(t)])

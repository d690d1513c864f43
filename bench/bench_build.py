"""Speed of the build: meshes and print files per design size, whole ``cppr-fab`` processes
against their budgets, and a like-for-like comparison with CadQuery (OpenCASCADE).

Run: ``python bench/bench_build.py [--repeat 3] [--sizes 10,15,50,200,500] [--runs 7]
[--only geometry,process,cadquery]``

* geometry: for each design family and notch count n, ``build_meshes`` (both tubes), the print
  files (``print_pose`` + ``stl_bytes`` per tube, ``threemf_bytes``) and, timed apart, the
  verification of every mesh written (``verify_tube`` + ``verify_pose``, as the build runs it),
  with the collector paused as the build runs; best of ``--repeat`` and the time per notch per
  tube of meshes + print files (budget: ≤ 2 ms up to n = 500) and with the verification. The
  templates too.
* process: every template as whole processes, medians of ``--runs``: ``build`` (budget 2.0 s),
  ``build --no-figures`` (1.0 s), ``check`` and ``simulate`` (0.6 s each). The machine's load
  average is printed before and after: other work on this 2-core machine inflates wall times.
* cadquery (only where CadQuery is importable; it is no dependency of cppr-fab): both tubes of
  the Table I template and of 15- and 25-notch flat-cut families built with OpenCASCADE booleans,
  meshed by its BRepMesh and written as face-split STL, against ours (meshes + STL), each library
  with its own default threads (manifold3d's and CadQuery's booleans and BRepMesh may use both
  cores: wall and CPU seconds are printed), in two OpenCASCADE models: CadQuery's own (true
  cylinders) and the same faceted solid as ours (our outlines as planar B-rep faces). Every written file is measured the same way
  (trimesh): triangles, volume, watertightness and the chord error, the largest distance by which
  the mesh lies inside the exact circles (checked on ours against its closed form). A ratio is
  printed only where both meshes keep the design's chord error, are watertight, their triangle
  counts and volumes agree within 5 % and both volumes are within 5 % of the exact B-rep volume;
  otherwise the bench says why, with the numbers.

  Why ``exportStl(tolerance=chord)`` gave twice our triangles: BRepMesh discretises every edge at
  half the deflection it is given, so its arcs were twice as fine as ours; and it checks no
  cylindrical face against a deflection at all (Delaunay from the boundary nodes), so its fans
  across a notched cylinder missed the tolerance by 27-52x all the same (Table I: chord error 0.26 mm
  outer tube, 0.14 mm inner). :func:`_occ_parameters` asks for what the design asks of ours.
"""

from __future__ import annotations

import argparse
import importlib
import math
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

PI = math.pi
TABLE1 = ((2.17, 3.63, 3.09, PI), (2.28, 3.70, 3.16, PI), (2.24, 3.68, 3.14, PI),
          (2.20, 3.65, 3.12, PI), (2.11, 3.55, 3.01, PI), (2.04, 3.32, 2.77, 0.0),
          (2.16, 3.62, 3.09, 0.0), (2.24, 3.68, 3.14, 0.0), (2.22, 3.66, 3.13, 0.0),
          (2.35, 3.72, 3.18, 0.0))
RADIAL = ((2.2, 9.5, 8.1, PI), (2.0, 10.5, 9.0, 0.0), (2.4, 8.0, 6.6, PI), (2.1, 11.0, 9.5, 0.0))
PRINTED = ((4.0, 6.5, 4.5, PI), (3.5, 7.0, 5.0, 0.0), (4.5, 6.0, 4.0, PI))


def family(name: str, n: int):
    """A design with n notches (the family's rows repeated), built from the dataclasses."""
    from cppr_fab.model.values import (Design, Fabrication, Material, NotchRow, NotchTable, Ridges,
                                Tube, TubeSection)

    mat = Material("bench", 50e3, 0.06)
    if name.startswith("nitinol"):
        cut = "radial" if "radial" in name else "flat"
        base = RADIAL if cut == "radial" else TABLE1
        o, i, c, chord, ridges = (4.02, 0.16), (3.50, 0.15), 3.3, 0.01, Ridges(False, 0.4, 0.2, 0.6)
        shape, method = "circle", "laser"
    else:
        shape = name.split("_")[1]
        cut, base = "flat", PRINTED
        o, i, c, chord, ridges = (10.0, 1.0), (7.6, 1.0), 5.0, 0.01, Ridges(True, 1.0, 0.5, 1.5)
        method = "print"
    rows = tuple(NotchRow(*base[k % len(base)]) for k in range(n))
    return Design(name=f"{name}_{n}", outer=Tube(TubeSection(shape, *o), mat),
                  inner=Tube(TubeSection(shape, *i), mat), fabrication=Fabrication(method, cut),
                  strain_design=0.02, base_length=5.0, tip_length=1.0, inner_extension=10.0,
                  ridges=ridges, chord_mm=chord, notches=NotchTable(c, rows))


def time_design(design, repeat: int) -> tuple[float, float, float, int]:
    """Best (mesh, print-file, verification seconds) over ``repeat`` runs, and the triangle count.

    Timed as the build runs them: with the cyclic garbage collector paused
    (:func:`cppr_fab.app.cli.cyclic_gc_paused`, as every ``cppr-fab build`` without FEA runs)."""
    from cppr_fab.app.cli import cyclic_gc_paused
    from cppr_fab.fabrication.meshes import build_meshes, print_pose, stl_bytes
    from cppr_fab.fabrication.threemf import threemf_bytes
    from cppr_fab.fabrication.verify import verify_pose, verify_tube

    best_mesh = best_files = best_verify = math.inf
    tris = 0
    for _ in range(repeat):
        with cyclic_gc_paused(True):
            t0 = time.perf_counter()
            m = build_meshes(design)
            t1 = time.perf_counter()
            posed = {w: print_pose(getattr(m, w)) for w in ("outer", "inner")}
            for w in ("outer", "inner"):
                stl_bytes(posed[w])
            threemf_bytes([("outer", m.outer), ("inner", m.inner)])
            t2 = time.perf_counter()
            for w in ("outer", "inner"):
                verify_pose(getattr(m, w), posed[w], verify_tube(design, w, getattr(m, w)))
            t3 = time.perf_counter()
        best_mesh, best_files = min(best_mesh, t1 - t0), min(best_files, t2 - t1)
        best_verify = min(best_verify, t3 - t2)
        tris = len(m.outer.faces) + len(m.inner.faces)
    return best_mesh, best_files, best_verify, tris


def design_from_spec(spec: str):
    """The design named by ``spec``: ``family:NAME:N`` (:func:`family`) or a design file's path,
    loaded and resolved as ``cppr-fab build`` does."""
    if spec.startswith("family:"):
        _, name, n = spec.split(":")
        return family(name, int(n))
    from cppr_fab.app.design_file import load_design
    from cppr_fab.model.design import resolve

    return resolve(load_design(Path(spec))).design


# --------------------------------------------------------------------------- CadQuery, like for like

#: triangle counts and mesh volumes must agree this closely before a ratio means anything
LIKE_FOR_LIKE = 0.05

#: the OpenCASCADE models of a tube compared with ours (``--write`` names and what they are)
CQ_MODELS = {
    "cadquery": "CadQuery's own model (true cylinders, BRepMesh to the same chord error)",
    "cadquery-faceted": "the same faceted solid as ours in OpenCASCADE (our outlines as planar B-rep faces)",
}

TUBES = ("outer", "inner")


def cadquery_supported(design) -> str | None:
    """Why CadQuery cannot build ``design`` here (None if it can)."""
    try:
        import cadquery  # noqa: F401
    except ImportError:
        return "CadQuery is not importable (pip install cadquery: a bench-only peer, no dependency)"
    if design.outer.section.shape != "circle" or design.cut != "flat" or design.ridges.enabled:
        return "the CadQuery model covers circular tubes with flat cuts and no ridges"
    return None


def _radii(design, which: str) -> tuple[float, float]:
    """The tube's outer and bore radii (mm)."""
    sec = (design.outer if which == "outer" else design.inner).section
    return sec.od / 2, sec.od / 2 - sec.wall


def _prism(poly, z0: float, z1: float):
    """A B-rep prism with planar side faces: the polygon ``poly`` (n × 2, mm) from z0 to z1."""
    import cadquery as cq

    wire = cq.Wire.makePolygon([cq.Vector(float(x), float(y), z0) for x, y in poly], close=True)
    return cq.Solid.extrudeLinear(cq.Face.makeFromWires(wire), cq.Vector(0, 0, z1 - z0))


def _cq_tube(design, which: str, model: str = "cadquery"):
    """One tube as an OpenCASCADE solid: the stock over the tube's span minus one box per notch,
    all boxes cut in one boolean (a compound), as ours are cut in one batched boolean.

    ``cadquery``: the stock is two true cylinders (the exact B-rep). ``cadquery-faceted``: the stock
    is our own tessellated outer outline minus our bore outline (:mod:`cppr_fab.model.outline`, the
    same vertices as our mesh), so both sides build the same faceted solid."""
    import cadquery as cq

    from cppr_fab.fabrication.placement import tube_span
    from cppr_fab.model.outline import inner_polygon, outer_polygon

    sec = (design.outer if which == "outer" else design.inner).section
    r1, r2 = _radii(design, which)
    z0, z1 = tube_span(design, which)
    if model == "cadquery-faceted":
        body = _prism(outer_polygon(sec, design.chord_mm), z0, z1).cut(
            _prism(inner_polygon(sec, design.chord_mm), z0 - 1.0, z1 + 1.0))
    else:
        base = cq.Vector(0, 0, z0)
        body = cq.Solid.makeCylinder(r1, z1 - z0, base).cut(cq.Solid.makeCylinder(r2, z1 - z0, base))
    boxes = []
    for row, z in zip(design.notches.rows, design.notches.z_bases(design.base_length)):
        g, phi = (row.g_outer, row.phi_outer) if which == "outer" else (row.g_inner, row.phi_inner)
        face = g - r1  # the cut face at x_own = g − r1; the backbone toward sign(cos φ)·x
        x0, x1 = (-2 * r1, face) if math.cos(phi) > 0 else (-face, 2 * r1)
        boxes.append(cq.Solid.makeBox(x1 - x0, 4 * r1, row.h, cq.Vector(x0, -2 * r1, z)))
    return body.cut(cq.Compound.makeCompound(boxes))


def _occ_parameters(chord_mm: float):
    """BRepMesh parameters under which OpenCASCADE's mesh keeps the chord error ``chord_mm`` (mm,
    absolute) that our mesh keeps, no finer and no coarser (the bench measures both, :func:`_chord_error`).

    * ``Deflection`` = 2·chord: ``BRepMesh_CurveTessellator`` discretises every edge at HALF the
      linear and angular deflection it is given, so ``exportStl(tolerance=chord)`` puts the arcs at
      chord/2 and makes about twice our triangles (the bench's old 7 244 vs 3 576).
    * ``Angle`` = π/2 (π/4 per edge segment after the halving): never binding on these tubes, so the
      chord governs the arcs as it governs our outlines.
    * ``DeflectionInterior`` = chord with ``ForceFaceDeflection``: faces checked at the chord itself,
      not at the mean of their edges' deflection (2·chord).
    * ``EnableControlSurfaceDeflectionAllSurfaces``: without it BRepMesh checks no cylindrical face
      against any deflection (``BRepMesh_MeshAlgoFactory``: plain Delaunay from the boundary nodes)
      and its fans across a notched cylinder span up to a radian: with the rest of these settings, the
      Table I outer tube comes out at 3 392 triangles (ours 3 576) but 1.13 mm inside the circle, through
      the 0.16 mm wall, its volume 5 % off. A count alone does not make meshes alike.
    * ``InParallel`` on, as ``exportStl`` does by default (faces meshed in parallel; CadQuery's
      booleans run in parallel too, as manifold3d's do).
    """
    from OCP.IMeshTools import IMeshTools_Parameters

    p = IMeshTools_Parameters()
    p.Deflection = 2 * chord_mm
    p.Angle = math.pi / 2
    p.DeflectionInterior = chord_mm
    p.ForceFaceDeflection = True
    p.EnableControlSurfaceDeflectionAllSurfaces = True
    p.InParallel = True
    return p


def write_cadquery(design, folder: Path, model: str = "cadquery") -> None:
    """Both tubes built by CadQuery (OpenCASCADE booleans), meshed by OpenCASCADE's BRepMesh (every
    face on its own, shared edges discretised once) with :func:`_occ_parameters` and written as
    binary STL by ``StlAPI_Writer`` (what ``Shape.exportStl`` does, with the parameters it does not
    expose)."""
    from OCP.BRepMesh import BRepMesh_IncrementalMesh
    from OCP.StlAPI import StlAPI_Writer

    for t in TUBES:
        solid = _cq_tube(design, t, model)  # a new solid each time: OpenCASCADE caches a mesh on the shape
        BRepMesh_IncrementalMesh(solid.wrapped, _occ_parameters(design.chord_mm))
        if not StlAPI_Writer().Write(solid.wrapped, str(folder / f"{t}.stl")):
            raise RuntimeError(f"StlAPI_Writer could not write {folder / f'{t}.stl'}")


def write_ours(design, folder: Path) -> None:
    """Both tubes by cppr-fab (batched manifold3d booleans), written as STL in the design frame."""
    from cppr_fab.fabrication.meshes import build_meshes, stl_bytes

    m = build_meshes(design)
    for t in TUBES:
        (folder / f"{t}.stl").write_bytes(stl_bytes(getattr(m, t)))


def _chord_error(mesh, radii: tuple[float, float]) -> tuple[float, int]:
    """The largest distance (mm) by which the mesh lies inside the exact circles of ``radii`` (the
    outer and bore cylinders, axis z), and the count of triangles it could not attribute.

    A triangle is on a cylinder when it is no z plane and all its corners are nearer that radius
    than the other one (within half the wall). Its distance from the axis is least on its xy
    projection's boundary, so its exact deviation is the radius minus the least distance from the
    origin to the projection's three edges: a strip triangle projects to its chord (the sagitta), a
    triangle spanning three angles reaches deeper. The other triangles must be the flat cut faces
    (normal ±x, spanning the wall); any other is counted as unattributed."""
    import numpy as np

    v, f, n = np.asarray(mesh.vertices), np.asarray(mesh.faces), np.asarray(mesh.face_normals)
    rho = np.hypot(v[:, 0], v[:, 1])[f]
    side = np.abs(n[:, 2]) < 0.5
    half = abs(radii[0] - radii[1]) / 2
    worst, seen = 0.0, np.zeros(len(f), dtype=bool)
    for r in radii:
        on = side & (np.abs(rho - r) < half).all(axis=1)
        seen |= on
        P = v[f[on]][:, :, :2]
        least = np.full(len(P), np.inf)
        for a, b in ((0, 1), (1, 2), (2, 0)):
            A, d = P[:, a], P[:, b] - P[:, a]
            L = np.einsum("ij,ij->i", d, d)
            s = np.clip(-np.einsum("ij,ij->i", A, d) / np.where(L > 0, L, 1.0), 0.0, 1.0)
            least = np.minimum(least, np.linalg.norm(A + s[:, None] * d, axis=1))
        if len(P):
            worst = max(worst, float(r - least.min()))
    cut_faces = np.abs(n[:, 0]) > 1 - 1e-6
    return worst, int((side & ~seen & ~cut_faces).sum())


def _measure(design, folder: Path) -> dict:
    """Per written STL: triangles, volume (mm³), watertightness (trimesh, vertices merged) and the
    chord error against the exact outer and bore circles (mm)."""
    import trimesh

    out = {}
    for t in TUBES:
        mesh = trimesh.load(str(folder / f"{t}.stl"), file_type="stl")  # merged vertices: watertightness
        chord, unattributed = _chord_error(mesh, _radii(design, t))
        out[t] = {"triangles": len(mesh.faces), "volume": float(mesh.volume), "watertight": bool(mesh.is_watertight),
                  "chord": chord, "unattributed": unattributed}
    return out


def _best(fn, repeat: int) -> tuple[float, float]:
    """Best wall and best CPU seconds (this process, all threads) of ``repeat`` calls of ``fn``:
    unlike wall time, CPU time hardly grows with the machine's load."""
    wall = cpu = math.inf
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall, cpu = min(wall, time.perf_counter() - t0), min(cpu, time.process_time() - c0)
    return wall, cpu


def _median_process(argv: list[str], runs: int) -> tuple[float, float]:
    """Median wall and median CPU seconds (user + system) of ``runs`` whole processes."""
    import resource
    import statistics
    import subprocess

    wall, cpu = [], []
    for _ in range(runs):
        c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run([sys.executable, *argv], check=True, stdout=subprocess.DEVNULL)
        wall.append(time.perf_counter() - t0)
        c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu.append(c1.ru_utime + c1.ru_stime - c0.ru_utime - c0.ru_stime)
    return statistics.median(wall), statistics.median(cpu)


def _our_sagitta(design, which: str) -> float:
    """Closed form of our outlines' chord error: the larger sagitta r (1 − cos(π/n)) of the tube's
    two circles, n segments each (:func:`cppr_fab.model.outline.circle_segments`)."""
    from cppr_fab.model.outline import circle_segments

    return max(r * (1 - math.cos(math.pi / circle_segments(r, design.chord_mm))) for r in _radii(design, which))


def _not_alike(design, ours: dict, theirs: dict, exact: dict) -> list[str]:
    """Why the two sets of files are not like for like (empty when they are): triangle counts and
    volumes within :data:`LIKE_FOR_LIKE` of each other, both volumes that close to the exact B-rep
    volume, both meshes watertight and within the design's chord error of the exact circles."""
    # STL corners are float32: ~1e-7 mm at these radii
    chord_ok = design.chord_mm * (1 + 1e-6) + 1e-6
    why = []
    for t in TUBES:
        a, b = ours[t], theirs[t]
        for key, unit in (("triangles", ""), ("volume", " mm³")):
            dev = b[key] / a[key] - 1
            if abs(dev) > LIKE_FOR_LIKE:
                why.append(f"{t} {key}: CadQuery {b[key]:.6g}{unit} vs ours {a[key]:.6g}{unit} ({100 * dev:+.1f} %)")
        for who, m in (("CadQuery", b), ("ours", a)):
            dev = m["volume"] / exact[t] - 1
            if abs(dev) > LIKE_FOR_LIKE:
                why.append(f"{t} {who}: volume {m['volume']:.6g} mm³ vs exact {exact[t]:.6g} mm³ ({100 * dev:+.1f} %)")
            if not m["watertight"]:
                why.append(f"{t} {who}: the STL is not watertight")
            if m["chord"] > chord_ok:
                why.append(f"{t} {who}: chord error {m['chord']:.5f} mm > {design.chord_mm:g} mm")
            if m["unattributed"]:
                why.append(f"{t} {who}: {m['unattributed']} triangles on neither cylinder nor a cut face")
    return why


def _tube_line(m: dict, exact: float, ours: dict | None = None) -> str:
    vs = f" ({100 * (m['triangles'] / ours['triangles'] - 1):+5.1f} % vs ours)" if ours else " " * 16
    return (f"{m['triangles']:6d} triangles{vs}, volume {m['volume']:9.4f} mm³ "
            f"({100 * (m['volume'] / exact - 1):+.3f} % vs exact B-rep {exact:.4f}), chord error {m['chord']:.5f} mm")


def compare_cadquery(label: str, spec: str, repeat: int, runs: int) -> None:
    """Print the like-for-like comparison for one design (:func:`design_from_spec`) against each of
    :data:`CQ_MODELS` (or why there is none). The whole processes load the design the same way."""
    import tempfile

    design = design_from_spec(spec)
    reason = cadquery_supported(design)
    if reason:
        print(f"CadQuery comparison skipped for {label}: {reason}")
        return
    me = str(Path(__file__).resolve())
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "ours").mkdir()
        ours_s = _best(lambda: write_ours(design, tmp / "ours"), repeat)
        ours = _measure(design, tmp / "ours")
        exact = {t: _cq_tube(design, t).Volume() for t in TUBES}
        for t in TUBES:  # the chord-error measure, checked on our mesh against its closed form
            closed = _our_sagitta(design, t)
            if abs(ours[t]["chord"] - closed) > 1e-6:
                raise SystemExit(f"chord-error measure {ours[t]['chord']:.7f} mm disagrees with our outlines' "
                                 f"sagitta {closed:.7f} mm ({t} tube)")
        print(f"CadQuery vs cppr-fab, {label} ({design.notches.n} notches, chord {design.chord_mm:g} mm): "
              "both tubes, booleans + mesh + STL files, each library's own threads")
        for t in TUBES:
            print(f"  ours     {t:5s} {_tube_line(ours[t], exact[t])}")
        ours_p, cq_times = None, {}
        for model, what in CQ_MODELS.items():
            (tmp / model).mkdir()
            cq_s = cq_times[model] = _best(lambda: write_cadquery(design, tmp / model, model), repeat)
            theirs = _measure(design, tmp / model)
            print(f"  {what}:")
            for t in TUBES:
                print(f"  CadQuery {t:5s} {_tube_line(theirs[t], exact[t], ours[t])}")
            why = _not_alike(design, ours, theirs, exact)
            if why:
                print(f"    in process: CadQuery {cq_s[0]:.3f} s (CPU {cq_s[1]:.3f}), ours {ours_s[0]:.3f} s "
                      f"(CPU {ours_s[1]:.3f}); no ratio, not like for like:")
                for w in why:
                    print(f"      {w}")
                continue
            if ours_p is None:
                ours_p = _median_process([me, "--write", "ours", spec, str(tmp / "ours")], runs)
            cq_p = _median_process([me, "--write", model, spec, str(tmp / model)], runs)
            for how, a, b in ((f"in process (best of {repeat})", cq_s, ours_s),
                              (f"whole process (imports included, median of {runs})", cq_p, ours_p)):
                print(f"    {how}: CadQuery {a[0]:.3f} s, ours {b[0]:.3f} s: CadQuery/ours = {a[0] / b[0]:.1f}x "
                      f"(CPU {a[1]:.3f} vs {b[1]:.3f} s: {a[1] / b[1]:.1f}x)")
            if model == "cadquery-faceted" and "cadquery" in cq_times:
                print(f"    (OpenCASCADE takes {cq_s[0] / cq_times['cadquery'][0]:.1f}x longer for these planar facets than for "
                      "its true cylinders above, so for CadQuery's own model the gap is smaller than this ratio)")


# --------------------------------------------------------------------------- whole cppr-fab processes

#: whole-process budgets (issue 9), seconds, median on the 2-core machine; ``build`` and
#: ``build --no-figures`` are per tube pair (issue 23: a robot of m segments gets m times them)
BUDGETS_S = {"build": 2.0, "build --no-figures": 1.0, "check": 0.6, "simulate": 0.6}
PER_PAIR = frozenset({"build", "build --no-figures"})


def design_kind(path: Path) -> str | None:
    """"robot" or "design" when the file validates against the robot or design-file schema that
    ``build`` reads it by, None otherwise (e.g. an explore SPACE file, templates/table1_space.json)."""
    import json

    import jsonschema

    from cppr_fab.app import design_file, robot_file

    data = json.loads(path.read_text())
    for kind, schema in (("robot", robot_file.schema()), ("design", design_file.schema())):
        if jsonschema.Draft202012Validator(schema).is_valid(data):
            return kind
    return None


def _pairs(path: Path) -> int:
    """Tube pairs (segments) a template builds."""
    import json

    return max(1, len(json.loads(path.read_text()).get("segments", ())))


def _commands(path: Path, out: Path, joints: Path) -> dict[str, list[str]]:
    import json

    robot = "segments" in json.loads(path.read_text())
    if robot:
        k = len(json.loads(path.read_text())["segments"])
        joints.write_text(json.dumps([{"z0_mm": 0.0, "segments": [{"q_mm": 0.5, "theta_deg": 30.0 * s}
                                                                  for s in range(k)]}]))
    run = ["-m", "cppr_fab"]
    return {
        "build": run + ["build", "--no-step", str(path), "-q", "-o", str(out)],
        "build --no-figures": run + ["build", "--no-step", str(path), "-q", "--no-figures", "-o", str(out)],
        "check": run + ["check", str(path)],
        "simulate": run + ["simulate", str(path)] + (["--joints", str(joints)] if robot else ["--q=-1,0,1"]),
    }


def whole_process(runs: int, bytecode_cache: bool = True, only: str = "") -> None:
    """Wall time of whole ``cppr-fab`` processes (start-up, imports, all files, report, exit), per
    template, median and best of ``runs``, against :data:`BUDGETS_S`. The median CPU time (user +
    system) is printed beside them: unlike wall time it hardly grows with the machine's load.

    As a user runs it: Python's bytecode cache on (``PYTHONDONTWRITEBYTECODE`` is dropped from the
    children's environment; compiling cppr-fab's own modules on every start costs 0.05–0.1 s), and
    one untimed run of each command first, which writes that cache and warms the disk.
    ``bytecode_cache=False`` keeps the environment as it is; ``only``: templates whose name contains
    it (default: every template)."""
    import os
    import resource
    import statistics
    import subprocess
    import tempfile

    env = dict(os.environ)
    if bytecode_cache:
        env.pop("PYTHONDONTWRITEBYTECODE", None)
    cache = "on" if "PYTHONDONTWRITEBYTECODE" not in env else "off (PYTHONDONTWRITEBYTECODE is set)"
    print(f"whole cppr-fab processes, median and best of {runs} runs after one untimed run; bytecode cache "
          f"{cache}; load average {os.getloadavg()[0]:.1f} (other work on this 2-core machine inflates these)")
    print(f"  {'template':32s} {'command':20s} {'median s':>8s} {'best s':>7s} {'CPU s':>6s} {'budget s':>8s} "
          f"{'per pair s':>10s}")
    over = []
    with tempfile.TemporaryDirectory() as tmp:
        for path in sorted(p for p in (REPO / "templates").glob("*.json") if only in p.stem):
            if design_kind(path) is None:
                print(f"  {path.stem:32s} skipped: not a design or robot file (no build, check or simulate)")
                continue
            cmds = _commands(path, Path(tmp), Path(tmp) / "joints.json")
            for label, argv in cmds.items():
                times, cpu = [], []
                subprocess.run([sys.executable, *argv], stdout=subprocess.DEVNULL, env=env)
                for _ in range(runs):
                    c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
                    t0 = time.perf_counter()
                    r = subprocess.run([sys.executable, *argv], stdout=subprocess.DEVNULL, env=env)
                    times.append(time.perf_counter() - t0)
                    c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
                    cpu.append(c1.ru_utime + c1.ru_stime - c0.ru_utime - c0.ru_stime)
                    if r.returncode not in (0, 1):  # 1: a check fails, still a full run
                        raise SystemExit(f"{' '.join(argv)} exited {r.returncode}")
                pairs = _pairs(path) if label in PER_PAIR else 1
                med, budget = statistics.median(times), BUDGETS_S[label] * pairs
                flag = "" if med <= budget else "  OVER BUDGET"
                if flag:
                    over.append(f"{path.stem} {label}")
                print(f"  {path.stem:32s} {label:20s} {med:8.3f} {min(times):7.3f} {statistics.median(cpu):6.3f} "
                      f"{budget:8.1f} {med / pairs:10.3f}{flag}")
    print(f"  load average after: {os.getloadavg()[0]:.1f}; " +
          (f"over budget: {', '.join(over)}" if over else "every median within its budget"))


def _write_main(argv: list[str]) -> int:
    """``--write ours|cadquery|cadquery-faceted SPEC FOLDER``: one whole process of the comparison."""
    which, spec, folder = argv
    design = design_from_spec(spec)
    if which in CQ_MODELS:
        write_cadquery(design, Path(folder), which)
    else:
        write_ours(design, Path(folder))
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--write"]:
        return _write_main(argv[1:])
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="in-process repeats (best is printed)")
    ap.add_argument("--runs", type=int, default=7, help="whole-process runs (median is printed)")
    ap.add_argument("--sizes", default="10,15,50,200,500")
    ap.add_argument("--only", default="geometry,process,cadquery", help="comma-separated parts to run")
    ap.add_argument("--templates", default="", help="whole processes of the templates whose name contains this")
    ap.add_argument("--no-bytecode-cache", action="store_true",
                    help="whole processes with the environment's PYTHONDONTWRITEBYTECODE (default: dropped)")
    args = ap.parse_args(argv)
    parts = set(args.only.split(","))
    if "geometry" in parts:
        geometry([int(s) for s in args.sizes.split(",")], args.repeat)
    if "process" in parts:
        whole_process(args.runs, bytecode_cache=not args.no_bytecode_cache, only=args.templates)
    if "cadquery" in parts:
        # not more notches: OpenCASCADE slows superlinearly (the outer tube's cylinder is one face with a
        # hole per notch): at 50 notches its two tubes took 45 s (true cylinders) and 15 s (faceted) here
        cases = [("the Table I template", str(REPO / "templates" / "table1_nitinol.json"))] + [
            ("the flat-cut nitinol family", f"family:nitinol_flat:{n}") for n in (15, 25)]
        for label, spec in cases:
            compare_cadquery(label, spec, args.repeat, args.runs)
            if "importable" in (cadquery_supported(design_from_spec(spec)) or ""):
                break  # said once is enough
    return 0


def geometry(sizes: list[int], repeat: int) -> None:
    """Meshes, print files and their verification per family and size, and per template (in
    process, best of ``repeat``). The budget (issue 9: ≤ 2 ms per notch per tube to n = 500) is
    for meshes plus print files; the verification #9 added beside it is printed apart and with
    them."""
    importlib.import_module("cppr_fab.fabrication.meshes")  # import cost excluded from the timings

    print(f"{'design':32s} {'n':>4s} {'mesh s':>8s} {'files s':>8s} {'verify s':>8s} "
          f"{'ms/notch/tube':>13s} {'+ verify':>8s} {'triangles':>9s}")
    worst = worst_all = 0.0

    def line(label: str, n: int, design) -> None:
        nonlocal worst, worst_all
        mesh_s, files_s, verify_s, tris = time_design(design, repeat if n <= 50 else 1)
        per = 1e3 * (mesh_s + files_s) / (2 * n)
        per_all = 1e3 * (mesh_s + files_s + verify_s) / (2 * n)
        worst, worst_all = max(worst, per), max(worst_all, per_all)
        flag = "  > 2 ms target" if per > 2.0 else ""
        print(f"{label:32s} {n:4d} {mesh_s:8.3f} {files_s:8.3f} {verify_s:8.3f} {per:13.3f} {per_all:8.3f} "
              f"{tris:9d}{flag}")

    for name in ("nitinol_flat", "nitinol_radial", "printed_hexagon", "printed_square", "printed_circle"):
        for n in sizes:
            line(name, n, family(name, n))

    from cppr_fab.model.design import resolve
    from cppr_fab.app.design_file import load_design

    for path in sorted((REPO / "templates").glob("*.json")):
        kind = design_kind(path)
        if kind != "design":
            why = "a multi-segment robot (timed as whole processes)" if kind else "not a design file"
            print(f"{'template ' + path.stem:32s} skipped: {why}")
            continue
        d = resolve(load_design(path)).design
        line("template " + path.stem, d.notches.n, d)
    print(f"worst ms/notch/tube (families and templates): meshes + print files {worst:.3f}, "
          f"with their verification {worst_all:.3f}")


if __name__ == "__main__":
    raise SystemExit(main())

"""Printed tubes' exact solids (OpenCASCADE booleans) and the B-rep primitives the STEP writer shares.

A printed tube is (stock − cutters) ∪ ridges, the mesh's construction (:mod:`cppr_fab.fabrication.solids`)
with exact surfaces, design frame, mm:

* the stock: coaxial cylinders (circle) or polygon prisms (square, hexagon) with their bore;
* a printed notch: the mesh's cutter as an exact solid — the half-space x_own < g − e over the
  notch (flat) or the wedge of half-angle g/(2 r₁) through the axis (radial), planar faces;
* a robot segment's transmission cuts: turned cutters;
* the centreline ridges as boxes united to the outer tube.

OpenCASCADE is imported inside the functions: this module loads without the extra.
"""

from __future__ import annotations

import math

import numpy as np

from cppr_fab.fabrication.placement import notch_cuts, ridge_profile, ridge_spans, tube_span
from cppr_fab.model.outline import inner_polygon, outer_polygon
from cppr_fab.model.values import Design

__all__ = ["annulus", "boolean", "print_tube", "ridge_solids"]


# Steps of a wedge cutter's far edge (outside the tube): below π/4 each, as the mesh's cutters.
_WEDGE_STEPS = 8
# Features (cutters, ridges) per chunk of a printed tube: a boolean's cost grows faster than its
# tool count on long faces, and each chunk costs a glue and a face merge (bench/bench_step.py).
_CHUNK = 8
# The least gap between features a chunk boundary goes in, mm.
_GAP = 1e-6


def _prism(poly: np.ndarray, z0: float, z1: float, hole: np.ndarray | None = None):
    """A prism of the CCW polygon ``poly`` (with an optional CCW ``hole``) from z0 to z1."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace, BRepBuilderAPI_MakePolygon
    from OCP.BRepPrimAPI import BRepPrimAPI_MakePrism
    from OCP.gp import gp_Pnt, gp_Vec

    def wire(p):
        mk = BRepBuilderAPI_MakePolygon()
        for x, y in p:
            mk.Add(gp_Pnt(float(x), float(y), float(z0)))
        mk.Close()
        return mk.Wire()

    face = BRepBuilderAPI_MakeFace(wire(poly), True)
    if hole is not None:
        w = wire(hole[::-1])  # a hole runs clockwise
        face.Add(w)
    return BRepPrimAPI_MakePrism(face.Face(), gp_Vec(0.0, 0.0, float(z1 - z0))).Shape()


def _stock(design: Design, which: str, z0: float, z1: float):
    """The uncut tube from z0 to z1: the section's outline with its bore, extruded (a circle's walls
    are true cylinders)."""
    from OCP.BRepPrimAPI import BRepPrimAPI_MakePrism
    from OCP.gp import gp_Vec

    sec = (design.outer if which == "outer" else design.inner).section
    if sec.shape == "circle":
        return BRepPrimAPI_MakePrism(annulus(sec.od / 2, sec.od / 2 - sec.wall, z0), gp_Vec(0.0, 0.0, z1 - z0)).Shape()
    return _prism(outer_polygon(sec, 1.0), z0, z1, hole=inner_polygon(sec, 1.0))


def _cutter_polygon(design: Design, which: str, g: float, s: float) -> np.ndarray:
    """The region a printed notch removes, in the section plane (the mesh's cutter, exact)."""
    sec = (design.outer if which == "outer" else design.inner).section
    big = 2.0 * max(sec.half_extent, sec.od / 2)
    if design.cut == "flat":
        d = g - sec.half_extent  # the cut face at x_own = d, x_own = s·x
        x0, x1 = (-big, d) if s > 0 else (-d, big)
        return np.array([[x0, -big], [x1, -big], [x1, big], [x0, big]])
    alpha = g / sec.od
    centre = math.pi if s > 0 else 0.0
    a = centre - alpha + np.arange(_WEDGE_STEPS + 1) * (2 * alpha / _WEDGE_STEPS)
    return np.vstack([[0.0, 0.0], np.column_stack([big * np.cos(a), big * np.sin(a)])])


def _turned(poly: np.ndarray, a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return poly @ np.array([[c, s], [-s, c]])


def _print_cutters(design: Design, which: str, z0: float, z1: float) -> list[tuple[float, float, np.ndarray]]:
    """The print model's cutters as (z_lo, z_hi, section polygon)."""
    margin = max(1.0, (design.outer if which == "outer" else design.inner).section.od)
    out = []
    zb, h, g, s = notch_cuts(design, which)
    for zj, hj, gj, sj in zip(zb, h, g, s):
        if gj > 0:
            lo = z0 - margin if zj <= z0 else zj
            hi = z1 + margin if zj + hj >= z1 else zj + hj
            out.append((lo, hi, _cutter_polygon(design, which, gj, sj)))
    pat = design.extras.get("transmission")
    gt = 0.0 if pat is None else (pat.g_outer if which == "outer" else pat.g_inner)
    if gt > 0:
        for zj, a in zip(pat.z_bases(), pat.angles()):
            for sj in (-1.0, 1.0):  # the cut centred on +x turned to a_j, and the one opposite
                out.append((zj, zj + pat.h, _turned(_cutter_polygon(design, which, gt, sj), a)))
    return out


def annulus(ro: float, ri: float, z: float):
    """The planar annulus of radii ro > ri (mm) at height z, as an OpenCASCADE face (normal +z)."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge, BRepBuilderAPI_MakeFace, BRepBuilderAPI_MakeWire
    from OCP.gp import gp_Ax2, gp_Circ, gp_Dir, gp_Pnt
    from OCP.TopoDS import TopoDS

    ax = gp_Ax2(gp_Pnt(0, 0, z), gp_Dir(0, 0, 1), gp_Dir(1, 0, 0))
    face = BRepBuilderAPI_MakeFace(BRepBuilderAPI_MakeWire(BRepBuilderAPI_MakeEdge(gp_Circ(ax, ro)).Edge()).Wire(), True)
    hole = BRepBuilderAPI_MakeWire(BRepBuilderAPI_MakeEdge(gp_Circ(ax, ri)).Edge()).Wire()
    face.Add(TopoDS.Wire(hole.Reversed()))
    return face.Face()


def _ridge_polygons(design: Design) -> list[tuple[float, float, np.ndarray]]:
    """The outer tube's ridges as (z_lo, z_hi, section polygon)."""
    spans = ridge_spans(design)
    prof = ridge_profile(design)
    if not spans or prof is None:
        return []
    w = prof.width / 2
    up = np.array([[-w, prof.y_floor], [w, prof.y_floor], [w, prof.y_top], [-w, prof.y_top]])
    down = np.array([[-w, -prof.y_top], [w, -prof.y_top], [w, -prof.y_floor], [-w, -prof.y_floor]])
    return [(a, b, p) for a, b in spans for p in (up, down)]


def ridge_solids(design: Design) -> list[tuple[float, float, object]]:
    """The outer tube's ridges as (z_lo, z_hi, solid)."""
    return [(a, b, _prism(p, a, b)) for a, b, p in _ridge_polygons(design)]


def _chunks(z0: float, z1: float, features: list, per: int) -> list[tuple[float, float]]:
    """Split [z0, z1] into z ranges of about ``per`` features (cutters, ridges) each, cut only midway
    through a gap that no feature spans, so every boundary meets the uncut stock section."""
    bounds, count, reach = [z0], 0, -math.inf
    for lo, hi, _ in sorted(features, key=lambda f: f[0]):
        cut = 0.5 * (reach + lo)
        if count >= per and lo > reach + _GAP and z0 + _GAP < cut < z1 - _GAP:
            bounds.append(cut)
            count = 0
        count += 1
        reach = max(reach, hi)
    return list(zip(bounds, bounds[1:] + [z1]))


def _chunk_key(za: float, zb: float, cutters: list, ridges: list) -> tuple:
    """What a chunk's solid depends on, its z measured from the chunk's start and rounded to 1e-9 mm
    (a thousandth of the 1e-6 mm the solids are checked to): chunks with equal keys are copies."""
    def rel(features):
        return tuple((round(lo - za, 9), round(hi - za, 9), np.round(p, 12).tobytes()) for lo, hi, p in features)
    return round(zb - za, 9), rel(cutters), rel(ridges)


def print_tube(design: Design, which: str):
    """A printed tube: (stock − cutters) ∪ ridges, as the mesh. OpenCASCADE's booleans grow faster
    than the tool count on one long face (a 200-notch tube took a minute), so the tube is built in
    axial chunks of a few features each, its faces merged within each chunk, and the chunks glued
    at their boundaries (full stock sections, which coincide exactly). The stock's faces stay split
    at the chunks' ends (as a laser tube's at its bands'): merged across them into one face with
    hundreds of holes, they cost the STEP writer twice the time (bench/bench_step.py).

    A chunk whose features repeat an earlier chunk's (a design of repeated notches) is that
    chunk's solid copied along z: the booleans, ~10 ms per feature, run once per distinct chunk."""
    from OCP.BOPAlgo import BOPAlgo_GlueFull
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Cut, BRepAlgoAPI_Fuse
    from OCP.BRepBuilderAPI import BRepBuilderAPI_Transform
    from OCP.gp import gp_Trsf, gp_Vec
    from OCP.ShapeUpgrade import ShapeUpgrade_UnifySameDomain

    z0, z1 = tube_span(design, which)
    cutters = _print_cutters(design, which, z0, z1)
    ridges = _ridge_polygons(design) if which == "outer" else []
    pieces, built = [], {}
    for za, zb in _chunks(z0, z1, cutters + ridges, _CHUNK):
        cs = [f for f in cutters if f[0] < zb and f[1] > za]
        rs = [f for f in ridges if f[0] < zb and f[1] > za]
        key = _chunk_key(za, zb, cs, rs)
        if key in built:
            shape, z_first = built[key]
            move = gp_Trsf()
            move.SetTranslation(gp_Vec(0.0, 0.0, za - z_first))
            pieces.append(BRepBuilderAPI_Transform(shape, move, True).Shape())
            continue
        piece = boolean(BRepAlgoAPI_Cut(), _stock(design, which, za, zb), [_prism(p, lo, hi) for lo, hi, p in cs])
        piece = boolean(BRepAlgoAPI_Fuse(), piece, [_prism(p, lo, hi) for lo, hi, p in rs])
        # the booleans leave the stock's faces split along the cutters' and ridges' planes: merge them
        unify = ShapeUpgrade_UnifySameDomain(piece, True, True, False)
        unify.Build()
        built[key] = (unify.Shape(), za)
        pieces.append(unify.Shape())
    glue = BRepAlgoAPI_Fuse()
    glue.SetGlue(BOPAlgo_GlueFull)
    return boolean(glue, pieces[0], pieces[1:])


def boolean(op, shape, tools: list):
    """One OpenCASCADE boolean of ``shape`` with every tool at once."""
    try:  # OCP 8 moved the shape lists
        from OCP.collections import List_TopoDS_Shape as ShapeList
    except ImportError:  # OCP 7.x
        from OCP.TopTools import TopTools_ListOfShape as ShapeList

    if not tools:
        return shape
    args, ts = ShapeList(), ShapeList()
    args.Append(shape)
    for t in tools:
        ts.Append(t)
    op.SetArguments(args)
    op.SetTools(ts)
    op.SetRunParallel(True)
    op.SetUseOBB(True)
    op.Build()
    if not op.IsDone():
        raise RuntimeError("OpenCASCADE boolean failed")
    return op.Shape()


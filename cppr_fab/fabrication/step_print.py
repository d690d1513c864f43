"""Printed tubes' exact solids and the B-rep primitives the STEP writer shares.

A printed tube is (stock − cutters) ∪ ridges, the mesh's construction (:mod:`cppr_fab.fabrication.solids`)
with exact surfaces, design frame, mm, built as a stack of z-prisms
(:mod:`cppr_fab.fabrication.step_slabs`) whose sections are 2D booleans of:

* the stock: the annulus (circle: coaxial cylinders) or the polygon with its bore (square, hexagon);
* a printed notch: the mesh's cutter, exact — the half-plane x_own < g − e over the notch (flat)
  or the wedge of half-angle g/(2 r₁) through the axis (radial), planar faces;
* a robot segment's transmission cuts: turned cutters;
* the centreline ridges: rectangles united to the outer tube.

OpenCASCADE is imported inside the functions: this module loads without the extra.
"""

from __future__ import annotations

import math

import numpy as np

from cppr_fab.fabrication.placement import notch_cuts, ridge_profile, ridge_spans, tube_span
from cppr_fab.model.outline import inner_polygon, outer_polygon
from cppr_fab.model.values import Design

__all__ = ["annulus", "boolean", "print_tube", "ridge_solids"]


# The least length of a slab (features' ends closer than this are one z), mm.
_GAP = 1e-6


def _prism(poly: np.ndarray, z0: float, z1: float):
    """A prism of the CCW polygon ``poly`` from z0 to z1 (mm)."""
    from OCP.BRepPrimAPI import BRepPrimAPI_MakePrism
    from OCP.gp import gp_Vec

    return BRepPrimAPI_MakePrism(_moved(_polygon_face(poly), z0), gp_Vec(0.0, 0.0, float(z1 - z0))).Shape()


def _cutter_polygon(design: Design, which: str, g: float, s: float) -> np.ndarray:
    """The region a printed notch removes, in the section plane: the mesh's cutter
    (:func:`cppr_fab.fabrication.solids._cutter_polygon`), whose edges are exact; its extra
    vertices lie outside the tube, where the sections' 2D booleans drop them."""
    from cppr_fab.fabrication.solids import _cutter_polygon as mesh_cutter

    return mesh_cutter((design.outer if which == "outer" else design.inner).section, design.cut, g, s)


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


def annulus(ro: float, ri: float, z: float, u0: float = 0.0):
    """The planar annulus of radii ro > ri (mm) at height z, as an OpenCASCADE face (normal +z), its
    circles' vertices at the angle u0 (rad)."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge, BRepBuilderAPI_MakeFace, BRepBuilderAPI_MakeWire
    from OCP.gp import gp_Ax2, gp_Circ, gp_Dir, gp_Pnt
    from OCP.TopoDS import TopoDS

    ax = gp_Ax2(gp_Pnt(0, 0, z), gp_Dir(0, 0, 1), gp_Dir(math.cos(u0), math.sin(u0), 0))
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


def _slabs(z0: float, z1: float, features: list) -> list:
    """The tube's slabs: [z0, z1] split at every feature's ends (clipped to the span, ends closer
    than _GAP merged), each named by its section key (stock always; the sorted polygons of the
    cutters (0) and ridges (1) over it); neighbours of equal key merged."""
    from cppr_fab.fabrication.step_slabs import Slab

    feats = [(max(lo, z0), min(hi, z1), kind, p.tobytes()) for lo, hi, kind, p in features]
    feats = [f for f in feats if f[1] - f[0] > _GAP]
    zs = sorted({z0, z1, *(f[0] for f in feats), *(f[1] for f in feats)})
    bounds = [z0]
    for z in zs[1:-1]:
        if z - bounds[-1] > _GAP and z1 - z > _GAP:
            bounds.append(z)
    bounds.append(z1)
    slabs: list = []
    for za, zb in zip(bounds, bounds[1:]):
        mid = 0.5 * (za + zb)
        key = tuple(sorted({(kind, p) for lo, hi, kind, p in feats if lo < mid < hi}))
        if slabs and slabs[-1].key == key:
            slabs[-1].zb = zb
        else:
            slabs.append(Slab(za, zb, key))
    return slabs


def print_tube(design: Design, which: str):
    """A printed tube: (stock − cutters) ∪ ridges, as the mesh, built face by face as a stack of
    z-prisms (:func:`cppr_fab.fabrication.step_slabs.stacked_solid`): every feature is a prism
    along z, so the tube is slabs of constant section between the features' ends. Each distinct
    section (stock − the cutters over it ∪ the ridges over it) and each pair of neighbouring
    sections' difference is one small 2D boolean, made once: a tube of 200 notches in a few
    distinct cuts costs a handful of 2D booleans and no 3D one."""
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Cut, BRepAlgoAPI_Fuse

    from cppr_fab.fabrication.step_slabs import faces, stacked_solid

    z0, z1 = tube_span(design, which)
    feats = [(lo, hi, 0, p) for lo, hi, p in _print_cutters(design, which, z0, z1)]
    if which == "outer":
        feats += [(lo, hi, 1, p) for lo, hi, p in _ridge_polygons(design)]
    stock = _stock_section(design, which)
    polygons: dict = {}

    def polygon(feature):  # (kind, the polygon's bytes) -> its face
        if feature not in polygons:
            polygons[feature] = _polygon_face(np.frombuffer(feature[1]).reshape(-1, 2))
        return polygons[feature]

    sections: dict = {}

    def section(key):  # the stock less the key's cutters (a section of its own), plus its ridges
        if key not in sections:
            cuts = tuple(f for f in key if f[0] == 0)
            add = [polygon(f) for f in key if f[0] == 1]
            if add:
                sections[key] = _unified(boolean(BRepAlgoAPI_Fuse(), section(cuts), add, parallel=False))
            elif cuts:
                sections[key] = _unified(boolean(BRepAlgoAPI_Cut(), stock, [polygon(f) for f in cuts], parallel=False))
            else:
                sections[key] = stock
        return sections[key]

    def difference(ka, kb):
        def minus(k1, k2):  # section k1 − section k2; empty when k2 keeps all k1 keeps
            if _contains(k2, k1):
                return []
            return faces(_unified(boolean(BRepAlgoAPI_Cut(), section(k1), [section(k2)], parallel=False)))

        return minus(ka, kb), minus(kb, ka)

    return stacked_solid(_slabs(z0, z1, feats), section, difference)


def _contains(kb: tuple, ka: tuple) -> bool:
    """Whether section kb holds section ka whatever the polygons: (stock − ∪C) ∪ ∪R grows as cutters
    go and ridges come, so kb ⊇ ka when kb's cutters are among ka's and ka's ridges among kb's (a
    single feature starting or ending at a z leaves one side of the difference empty)."""
    cuts_a, cuts_b = {f for f in ka if f[0] == 0}, {f for f in kb if f[0] == 0}
    ridges_a, ridges_b = {f for f in ka if f[0] == 1}, {f for f in kb if f[0] == 1}
    return cuts_b <= cuts_a and ridges_a <= ridges_b


def _stock_section(design: Design, which: str):
    """The uncut section at z = 0 as a planar face: the annulus (circle) or the outline with its bore."""
    sec = (design.outer if which == "outer" else design.inner).section
    if sec.shape == "circle":
        return annulus(sec.od / 2, sec.od / 2 - sec.wall, 0.0)
    return _polygon_face(outer_polygon(sec, 1.0), inner_polygon(sec, 1.0))


def _polygon_face(poly: np.ndarray, hole: np.ndarray | None = None):
    """The planar face at z = 0 of the CCW polygon ``poly`` (with an optional CCW ``hole``)."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace, BRepBuilderAPI_MakePolygon
    from OCP.gp import gp_Pnt

    def wire(p):
        mk = BRepBuilderAPI_MakePolygon()
        for x, y in p:
            mk.Add(gp_Pnt(float(x), float(y), 0.0))
        mk.Close()
        return mk.Wire()

    face = BRepBuilderAPI_MakeFace(wire(poly), True)
    if hole is not None:
        face.Add(wire(hole[::-1]))  # a hole runs clockwise
    return face.Face()


def _unified(shape):
    """A 2D boolean's faces merged where they share a plane, their edges where they share a curve."""
    from OCP.ShapeUpgrade import ShapeUpgrade_UnifySameDomain

    unify = ShapeUpgrade_UnifySameDomain(shape, True, True, False)
    unify.Build()
    return unify.Shape()


def _moved(shape, z: float):
    from OCP.BRepBuilderAPI import BRepBuilderAPI_Transform
    from OCP.gp import gp_Trsf, gp_Vec

    t = gp_Trsf()
    t.SetTranslation(gp_Vec(0.0, 0.0, float(z)))
    return BRepBuilderAPI_Transform(shape, t, True).Shape()


def boolean(op, shape, tools: list, parallel: bool = True):
    """One OpenCASCADE boolean of ``shape`` with every tool at once (``parallel``: OpenCASCADE's
    threads, worth it on large 3D shapes only)."""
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
    op.SetRunParallel(parallel)
    op.SetUseOBB(True)
    op.Build()
    if not op.IsDone():
        raise RuntimeError("OpenCASCADE boolean failed")
    return op.Shape()


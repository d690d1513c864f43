"""The solids of a notched tube, built with manifold3d in the design frame (mm).

Each tube is built from exact float64 prisms (our own vertex arrays, so no primitive ever falls back
to manifold's global circle resolution) and one batched manifold3d boolean per kind::

    (stock − ⋃ notch cutters) ∪ ⋃ ridges

The stock is the tessellated outer outline minus the tessellated bore (:mod:`cppr_fab.model.outline`,
chord error ``chord_mm``), extruded over the tube length as one mesh. The cutters are pairwise
disjoint, so all of them form ONE manifold and the subtraction runs once; likewise the ridges and
the union (outer tube only). A flat notch cutter is a box that removes every point with
x_own < g − e over the notch length; a radial cutter is a wedge with its apex on the axis that
removes the sector of half-angle g/(2 r₁) centred on −x_own (x_own = s·x, see
:mod:`cppr_fab.fabrication.placement`). A robot segment's transmission notches (symmetric pairs of
the same cutters, turned to each notch's angle) are subtracted in the same boolean. The result is
simplified within manifold's own tolerance.

:func:`tube_solid` builds a whole tube or any z range of it (e.g. one periodic notch cell for the
finite-element model): the same stock, cutters and ridges, clipped to the range.
"""

from __future__ import annotations

import math

import manifold3d
import numpy as np

from cppr_fab.fabrication.placement import notch_cuts, ridge_profile, ridge_spans, tube_span
from cppr_fab.model.outline import inner_polygon, outer_polygon
from cppr_fab.model.values import Design, TubeSection

__all__ = ["tube_solid"]

# Steps of the far arc of a radial cutter wedge: its half-angle is below π, so each step is below
# π/4 and, with the arc at radius 2 r₁, every chord stays at r ≥ 2 r₁ cos(π/8) > r₁, off the tube.
_WEDGE_STEPS = 8


def _prisms(polys: np.ndarray, z0s: np.ndarray, z1s: np.ndarray) -> manifold3d.Manifold:
    """One manifold of k disjoint prisms, exact float64 vertices.

    polys : (k, n, 2) float, mm — CCW outlines, each star-shaped from its vertex 0 (caps are fans
    from it); prism i spans z ∈ [z0s[i], z1s[i]].
    """
    P = np.asarray(polys, dtype=np.float64)
    k, n, _ = P.shape
    v = np.zeros((k, 2, n, 3))
    v[:, :, :, :2] = P[:, None]
    v[:, 0, :, 2] = np.asarray(z0s, dtype=np.float64)[:, None]
    v[:, 1, :, 2] = np.asarray(z1s, dtype=np.float64)[:, None]
    i = np.arange(n)
    nxt = (i + 1) % n
    sides = np.concatenate([np.column_stack([i, nxt, n + nxt]), np.column_stack([i, n + nxt, n + i])])
    f = np.arange(1, n - 1)
    bottom = np.column_stack([np.zeros_like(f), f + 1, f])
    top = np.column_stack([np.full_like(f, n), n + f, n + f + 1])
    one = np.concatenate([bottom, top, sides])
    tris = (one[None] + (np.arange(k) * 2 * n)[:, None, None]).reshape(-1, 3)
    mesh = manifold3d.Mesh64(vert_properties=v.reshape(-1, 3), tri_verts=tris.astype(np.uint64))
    return manifold3d.Manifold(mesh)


def _annulus_prism(outer: np.ndarray, bore: np.ndarray, z0: float, z1: float) -> manifold3d.Manifold:
    """The stock tube: convex CCW ``outer`` outline with the convex ``bore`` removed, z0 to z1.

    Built directly (exact float64 vertices, the bore in the mesh rather than a boolean): the side
    walls are quads split in two, the end caps are the annulus triangulated by manifold3d.
    """
    outer = np.asarray(outer, dtype=np.float64)
    bore = np.asarray(bore, dtype=np.float64)
    no, ni = len(outer), len(bore)
    ring = np.vstack([outer, bore[::-1]])  # cap polygon: outer CCW, hole CW
    m = no + ni
    v = np.zeros((2 * m, 3))
    v[:m, :2] = ring
    v[m:, :2] = ring
    v[:m, 2] = z0
    v[m:, 2] = z1

    def walls(start: int, count: int) -> np.ndarray:
        i = start + np.arange(count)
        nxt = start + (np.arange(count) + 1) % count
        return np.concatenate([np.column_stack([i, nxt, m + nxt]), np.column_stack([i, m + nxt, m + i])])

    cap = np.asarray(manifold3d.triangulate([outer, bore[::-1]]), dtype=np.int64)
    tris = np.concatenate([walls(0, no), walls(no, ni), cap + m, cap[:, ::-1]]).astype(np.uint64)
    return manifold3d.Manifold(manifold3d.Mesh64(vert_properties=v, tri_verts=tris))


def _rect(x0: float, x1: float, y0: float, y1: float) -> np.ndarray:
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=np.float64)


def _cutter_polygon(sec: TubeSection, cut: str, g: float, s: float) -> np.ndarray:
    """Design-frame outline of the region a notch removes (backbone toward s·x), 10 vertices.

    Flat: the half-plane x_own < g − e, as a rectangle reaching 2·(outer radius) beyond the tube
    (its cut edge is exact: x = ±(g − e)). Radial: the wedge with its apex on the axis and
    half-angle g/(2 r₁) about −x_own, its far arc in 8 steps (≤ π/4) at radius 2 r₁.
    """
    e = sec.half_extent
    big = 2.0 * max(e, sec.od / 2)
    if cut == "flat":
        d = g - e  # cut face at x_own = d
        x0, x1 = (-big, d) if s > 0 else (-d, big)
        # extra vertices on the far edge (outside the tube) give every cutter the wedge's
        # vertex count, so all cutters go into one array
        far = np.linspace(-big, big, _WEDGE_STEPS)
        if s > 0:
            pts = [[x1, -big], [x1, big]] + [[x0, y] for y in far[::-1]]
        else:
            pts = [[x0, big], [x0, -big]] + [[x1, y] for y in far]
        return np.array(pts, dtype=np.float64)
    alpha = g / sec.od  # half-angle g / (2 r₁)
    centre = math.pi if s > 0 else 0.0
    a = centre - alpha + np.arange(_WEDGE_STEPS + 1) * (2 * alpha / _WEDGE_STEPS)
    arc = np.column_stack([big * np.cos(a), big * np.sin(a)])
    return np.vstack([[0.0, 0.0], arc])


def _transmission_cutters(design: Design, which: str, z0: float, z1: float,
                          margin: float) -> list[manifold3d.Manifold]:
    """A robot segment's symmetric transmission notches (``design.extras["transmission"]``, a
    :class:`cppr_fab.model.transmission.Pattern`) in [z0, z1] as two manifolds: the cuts at a_j and
    those at a_j + π. Each set is pairwise disjoint (gap > 0); a radial pair meets on the axis, so the
    two halves go in separate manifolds. A cut crossing z0 or z1 runs past it, as notch cutters do."""
    pat = design.extras.get("transmission")
    if pat is None:
        return []
    sec = (design.outer if which == "outer" else design.inner).section
    g = pat.g_outer if which == "outer" else pat.g_inner
    if g == 0:  # this tube is not cut through the transmission (design_cut's "uncut")
        return []
    z, angles = np.asarray(pat.z_bases(), dtype=np.float64), np.asarray(pat.angles(), dtype=np.float64)
    inside = (z < z1) & (z + pat.h > z0)
    z, angles = z[inside], angles[inside]
    if not len(z):
        return []
    lo = np.where(z <= z0, z0 - margin, z)
    hi = np.where(z + pat.h >= z1, z1 + margin, z + pat.h)
    out = []
    for s in (-1.0, 1.0):  # s = −1: the cut centred on +x (the angle a_j itself); +1: on −x
        base = _cutter_polygon(sec, design.cut, g, s)
        polys = [base @ np.array([[math.cos(a), math.sin(a)], [-math.sin(a), math.cos(a)]]) for a in angles]
        out.append(_prisms(np.array(polys), lo, hi))
    return out


def tube_solid(design: Design, which: str, z_range: tuple[float, float] | None = None) -> manifold3d.Manifold:
    """One tube: (stock annulus − all notch cutters) ∪ all ridges, then simplified.

    ``z_range`` (mm, design frame): build only the part of the tube in [za, zb] ∩ its span (default:
    the whole tube). Cutters and ridges are clipped to the range; a cutter crossing either end of
    the range runs past it, so the cut opens the end instead of leaving a coplanar face.

    The cutters are pairwise disjoint (notches are c > 0 apart) and so are the ridges (at most
    touching), so each set is ONE manifold of many prisms and each boolean runs once, whatever
    the notch count: one subtraction for the notches, one union for the ridges (outer tube only).
    Subtracting first matters: ridges united into the long, uncut stock faces would turn them into
    long triangles overlapping every cutter, and the subtraction would go quadratic in n.
    """
    tube = design.outer if which == "outer" else design.inner
    sec, chord = tube.section, design.chord_mm
    z0, z1 = tube_span(design, which)
    if z_range is not None:
        z0, z1 = max(z0, float(z_range[0])), min(z1, float(z_range[1]))
        if not z1 > z0:
            raise ValueError(f"z range {z_range} does not overlap the {which} tube")
    margin = max(1.0, sec.od)
    body = _annulus_prism(outer_polygon(sec, chord), inner_polygon(sec, chord), z0, z1)
    zb, h, g, s = notch_cuts(design, which)
    inside = (zb < z1) & (zb + h > z0) & (g > 0)  # g_inner = 0: the inner tube is uncut there, no cutter
    zb, h, g, s = zb[inside], h[inside], g[inside], s[inside]
    cutters = []
    if len(zb):
        polys = np.array([_cutter_polygon(sec, design.cut, gj, sj) for gj, sj in zip(g, s)])
        # a notch at the range's end opens it: run its cutter beyond the end (no coplanar end faces)
        lo = np.where(zb <= z0, z0 - margin, zb)
        hi = np.where(zb + h >= z1, z1 + margin, zb + h)
        cutters.append(_prisms(polys, lo, hi))
    # made after the notch cutters: manifold3d numbers each new solid, and the order of the
    # boolean's output triangles follows those numbers
    cutters += _transmission_cutters(design, which, z0, z1, margin)
    result = manifold3d.Manifold.batch_boolean([body, *cutters], manifold3d.OpType.Subtract) if cutters else body
    spans = np.asarray(ridge_spans(design) if which == "outer" else [], dtype=np.float64).reshape(-1, 2)
    spans = np.column_stack([np.maximum(spans[:, 0], z0), np.minimum(spans[:, 1], z1)])
    spans = spans[spans[:, 1] > spans[:, 0]]
    if len(spans):
        prof = ridge_profile(design)
        assert prof is not None
        w = prof.width / 2
        up = _rect(-w, w, prof.y_floor, prof.y_top)
        down = _rect(-w, w, -prof.y_top, -prof.y_floor)
        k = len(spans)
        polys = np.concatenate([np.repeat(up[None], k, 0), np.repeat(down[None], k, 0)])
        ridges = _prisms(polys, np.tile(spans[:, 0], 2), np.tile(spans[:, 1], 2))
        result = manifold3d.Manifold.batch_boolean([result, ridges], manifold3d.OpType.Add)
    # drop the slivers a cut face grazing a bore vertex line leaves (heights ~1e-15 mm) and the
    # collinear vertices of split edges; surfaces move by less than manifold's own tolerance
    # (~1e-12 of the bounding box), which the booleans already work to
    result = result.simplify()
    status = result.status()
    if status != manifold3d.Error.NoError:
        raise RuntimeError(f"manifold3d failed on the {which} tube: {status}")
    return result

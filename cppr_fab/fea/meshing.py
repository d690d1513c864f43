"""Quadratic-tetrahedron meshes of a notch cell: a layered section mesh swept along the tube axis.

A notch cell (:mod:`cppr_fab.fea.cell`) is prismatic piece by piece: the stock section over the
two half rigid parts and the notched section over the notch. So it is meshed as a 2-D mesh of the
stock section (or its half y ≥ 0) that conforms to the cut edges, swept along z in layers; over the notch the
triangles inside the cutter are left out. Every tetrahedron edge that crosses the section's
boundary lies on it, so the mesh's outer surface is the section outlines themselves (the same
tessellated polygons and cut lines as the print meshes) and no surface is ever re-sampled.

Why not an isotropic tetrahedral mesher (gmsh on the print STL): a 0.1 mm wall with two elements
through it at an isotropic size of 0.05 mm over a 6 mm cell of a 3 mm tube is ~1.5 M P2 unknowns;
the bending field varies slowly around the tube and along it, so elements stretched to a few wall
thicknesses in those directions give the same answer (the convergence study says how close) at a
twentieth of the cost, and only a structured sweep makes them.

Section mesh ("spokes"): the wall between the bore polygon and the outer polygon is divided by
spokes — segments from a bore point to an outer point — on the x axis (y = 0), at even angles
(spacing ``circ_mm`` on the outer surface; each moved onto a nearby polygon vertex), at evenly
spread angles in gaps the cut edges leave wider, and along each cut edge (the flat cut's line x_own = g − e where it
crosses the wall, a radial cut's two radii). Each spoke carries ``n_wall + 1`` nodes evenly
spaced along it, so every through-wall path crosses ``n_wall`` ≥ 2 triangles. Between two spokes
the wall is a strip of ``n_wall`` cells; polygon vertices that fall strictly between two spoke
ends become extra nodes of the strip's outermost or innermost cell, so the boundary follows the
polygon exactly whatever the spoke spacing (element size and chord error are independent). Cells
are triangulated by zipping their two chains. Only the half y ≥ 0 is built; the full section is
it and its mirror image (every cell is symmetric about the bending plane; the solver can use the
half alone).

Sweep: each triangle × layer is a prism cut into three tetrahedra by the vertex-order rule (each
quad face split on the diagonal from the lower-numbered node's top to the higher one's bottom),
which makes neighbouring prisms agree on their shared faces.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["SectionMesh", "CellMesh", "ray_hit", "section_mesh", "z_layers", "sweep"]


@dataclass(frozen=True)
class SectionMesh:
    """A 2-D triangle mesh of the stock section, mm.

    points (n, 2); triangles (m, 3) counter-clockwise; removed (m,) bool — inside the notch
    cutter (left out over the notch); n_wall — triangles through the wall on every spoke; half —
    only the half y ≥ 0 (the mirror plane y = 0 is a boundary).
    """

    points: np.ndarray
    triangles: np.ndarray
    removed: np.ndarray
    n_wall: int
    half: bool = False


@dataclass(frozen=True)
class CellMesh:
    """A tetrahedral mesh of a cell, mm: points (3, n) and tets (4, m) as scikit-fem takes them.

    ``z_planes`` are the layer planes (the first is z = 0, the last z = L). ``half``: only the
    half y ≥ 0 of a cell symmetric about the bending plane y = 0 (the solver then imposes the
    symmetry condition u_y = 0 there and doubles the reactions).
    """

    points: np.ndarray
    tets: np.ndarray
    z_planes: np.ndarray
    half: bool = False


def ray_hit(poly: np.ndarray, ang: float) -> np.ndarray:
    """Where the ray from the origin at angle ``ang`` leaves the convex polygon ``poly``."""
    d = np.array([math.cos(ang), math.sin(ang)])
    p, q = poly, np.roll(poly, -1, axis=0)
    e = q - p
    den = d[0] * e[:, 1] - d[1] * e[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (p[:, 0] * e[:, 1] - p[:, 1] * e[:, 0]) / den  # distance along the ray
        s = (p[:, 0] * d[1] - p[:, 1] * d[0]) / den  # position along the edge
    ok = (np.abs(den) > 1e-300) & (s >= -1e-12) & (s <= 1 + 1e-12) & (t > 0)
    return float(t[ok].max()) * d


def _angle(p: np.ndarray) -> np.ndarray:
    return np.mod(np.arctan2(p[..., 1], p[..., 0]), 2 * math.pi)


def _between(a: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Angles a strictly inside the CCW arc from lo to hi (mod 2π)."""
    span = (hi - lo) % (2 * math.pi)
    return ((a - lo) % (2 * math.pi) > 1e-12) & ((a - lo) % (2 * math.pi) < span - 1e-12)


def section_mesh(outer: np.ndarray, bore: np.ndarray, cut_spokes: list[tuple[np.ndarray, np.ndarray]],
                 inside_cutter, *, circ_mm: float, n_wall: int, half: bool = False) -> SectionMesh:
    """Mesh the wall between the convex CCW polygons ``bore`` ⊂ ``outer`` (both around the origin).

    cut_spokes : [(bore point, outer point)] — the cut edges across the wall (each a straight
    segment from the bore polygon to the outer polygon). inside_cutter : callable (k, 2) → (k,)
    bool, true for points the notch removes. circ_mm : largest spoke spacing on the outer surface,
    independent of the polygons' vertex spacing (vertices between two spokes become boundary nodes
    of the strip); n_wall : triangles through the wall (≥ 2).

    The section and the cut must be mirror-symmetric about y = 0 (every tube section and cutter
    of :mod:`cppr_fab.fea.cell` is). The half y ≥ 0 is meshed, with spokes on the x axis at both
    ends; ``half`` returns it, otherwise it is joined to its mirror image along y = 0 (the same
    nodes on that line), so the full and the half mesh are exactly the same triangles.
    """
    outer = np.asarray(outer, dtype=np.float64)
    bore = np.asarray(bore, dtype=np.float64)
    if n_wall < 2:
        raise ValueError(f"n_wall must be at least 2 (two elements through the wall), got {n_wall}")
    for name, poly in (("outer", outer), ("bore", bore)):
        _require_mirror_symmetric(name, poly)
    r_out = float(np.hypot(outer[:, 0], outer[:, 1]).max())
    step = circ_mm / r_out  # angular spacing of the even spokes
    upper = [(b, o) for b, o in cut_spokes if min(b[1], o[1]) > 0]  # the mirror gives the others
    # angular windows the cut edges span (plus a margin): no ray spoke may enter them
    windows = []
    for b, o in upper:
        ab, ao = float(_angle(b)), float(_angle(o))
        lo, hi = (ab, ao) if (ao - ab) % (2 * math.pi) < math.pi else (ao, ab)
        windows.append((lo - 0.3 * step, hi + 0.3 * step))

    def free(a: np.ndarray) -> np.ndarray:
        ok = (a > 0.3 * step) & (a < math.pi - 0.3 * step)
        for lo, hi in windows:
            ok &= ~_between(a, lo, hi)
        return ok

    # ray spokes evenly spread over the half turn at the spoke spacing, each moved onto a polygon
    # vertex within 0.3 of a spacing (a spoke end next to a vertex would make a sliver), then the
    # x axis at both ends and an even fill of gaps the cut windows leave wider than the spacing
    m_even = max(2, int(math.ceil(math.pi / step - 1e-9)))
    cand = np.sort(np.concatenate([_angle(outer), _angle(bore)]))
    keep: list[float] = [0.0]
    for a in math.pi * np.arange(1, m_even) / m_even:
        near = cand[np.argmin(np.abs(cand - a))]
        a = float(near) if abs(near - a) < 0.3 * math.pi / m_even else float(a)
        if free(np.array([a]))[0]:
            keep.append(a)
    spokes: list[tuple[float, np.ndarray, np.ndarray]] = []  # (sort angle, bore pt, outer pt)
    for a in keep[1:]:
        spokes.append((a, ray_hit(bore, a), ray_hit(outer, a)))
    for a in (0.0, math.pi):  # the spokes on the x axis lie exactly on y = 0
        spokes.append((a, *(np.array([ray_hit(poly, a)[0], 0.0]) for poly in (bore, outer))))
    for b, o in upper:
        spokes.append((float(_angle(0.5 * (b + o))), np.asarray(b, float), np.asarray(o, float)))
    spokes.sort(key=lambda s: s[0])
    filled: list[tuple[float, np.ndarray, np.ndarray]] = []
    for k, s in enumerate(spokes[:-1]):
        filled.append(s)
        a0, a1 = float(_angle(s[2])), float(_angle(spokes[k + 1][2]))
        gap = a1 - a0
        m = int(math.ceil(gap / step - 1e-9))
        for i in range(1, m):
            a = a0 + gap * i / m
            if free(np.array([a]))[0]:
                filled.append((a, ray_hit(bore, a), ray_hit(outer, a)))
    filled.append(spokes[-1])
    spokes = sorted(filled, key=lambda s: s[0])

    pts: list[np.ndarray] = []

    def add(p: np.ndarray) -> int:
        pts.append(np.asarray(p, dtype=np.float64))
        return len(pts) - 1

    t = np.linspace(0.0, 1.0, n_wall + 1)
    nodes = [[add(b + ti * (o - b)) for ti in t] for _, b, o in spokes]  # bore → outer
    ang_o, ang_b = _angle(outer), _angle(bore)
    extra_o = {i: add(outer[i]) for i in range(len(outer))}
    extra_b = {i: add(bore[i]) for i in range(len(bore))}
    tris: list[tuple[int, int, int]] = []
    for k in range(len(spokes) - 1):
        a, b = nodes[k], nodes[k + 1]
        sa, sb = spokes[k], spokes[k + 1]
        eo = _chain_extras(ang_o, outer, sa[2], sb[2])
        eb = _chain_extras(ang_b, bore, sa[1], sb[1])
        for j in range(n_wall):
            inner_chain = [a[j]] + ([extra_b[i] for i in eb] if j == 0 else []) + [b[j]]
            outer_chain = [a[j + 1]] + ([extra_o[i] for i in eo] if j == n_wall - 1 else []) + [b[j + 1]]
            tris += _zip(inner_chain, outer_chain)
    P = np.array(pts)
    T = np.array(tris, dtype=np.int64)
    # drop unused extra nodes and renumber
    alive = np.zeros(len(P), dtype=bool)
    alive[T.ravel()] = True
    new = np.cumsum(alive) - 1
    P, T = P[alive], new[T]
    if not half:
        P, T = _mirrored(P, T)
    area = _signed_area(P, T)
    flip = area < 0
    T[flip] = T[flip][:, [0, 2, 1]]
    if np.any(np.abs(area) <= 1e-14 * r_out * r_out):
        raise RuntimeError("section mesh has a degenerate triangle")
    centroids = P[T].mean(axis=1)
    return SectionMesh(points=P, triangles=T, removed=np.asarray(inside_cutter(centroids), dtype=bool),
                       n_wall=n_wall, half=half)


def _require_mirror_symmetric(name: str, poly: np.ndarray) -> None:
    """Raise ValueError unless the polygon's vertex set is its own mirror image about y = 0."""
    scale = float(np.abs(poly).max())
    mirror = poly * [1.0, -1.0]
    d = np.min(np.hypot(*(mirror[:, None, :] - poly[None, :, :]).transpose(2, 0, 1)), axis=1)
    if d.max() > 1e-9 * scale:
        raise ValueError(f"the {name} outline is not mirror-symmetric about y = 0; the cell mesher needs it")


def _mirrored(P: np.ndarray, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The half mesh (y ≥ 0) joined to its mirror image; nodes on y = 0 are shared."""
    on_axis = P[:, 1] == 0.0
    image = np.where(on_axis, np.arange(len(P)), len(P) + np.cumsum(~on_axis) - 1)
    P2 = np.concatenate([P, P[~on_axis] * [1.0, -1.0]])
    return P2, np.concatenate([T, image[T][:, [0, 2, 1]]])


def _chain_extras(ang: np.ndarray, poly: np.ndarray, p0: np.ndarray, p1: np.ndarray) -> list[int]:
    """Indices of polygon vertices strictly between boundary points p0 → p1 (CCW), in order."""
    lo, hi = float(_angle(p0)), float(_angle(p1))
    idx = np.nonzero(_between(ang, lo, hi))[0]
    # vertices coinciding with an end point are the end point itself
    idx = [i for i in idx if min(np.hypot(*(poly[i] - p0)), np.hypot(*(poly[i] - p1))) > 1e-12]
    return sorted(idx, key=lambda i: (ang[i] - lo) % (2 * math.pi))


def _zip(inner: list[int], outer: list[int]) -> list[tuple[int, int, int]]:
    """Triangulate the cell between two chains running the same way (both from spoke a to spoke b)."""
    out, i, o = [], 0, 0
    while i < len(inner) - 1 or o < len(outer) - 1:
        # advance the chain that is behind (by index fraction); ties advance the outer chain
        fi = (i + 1) / (len(inner) - 1) if i < len(inner) - 1 else math.inf
        fo = (o + 1) / (len(outer) - 1) if o < len(outer) - 1 else math.inf
        if fo <= fi:
            out.append((inner[i], outer[o], outer[o + 1]))
            o += 1
        else:
            out.append((inner[i], outer[o], inner[i + 1]))
            i += 1
    return out


def _signed_area(P: np.ndarray, T: np.ndarray) -> np.ndarray:
    a, b, c = P[T[:, 0]], P[T[:, 1]], P[T[:, 2]]
    return 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))


def z_layers(breaks: list[float], dz_max: float, dz_min: float, growth: float = 1.5,
             graded: list[bool] | None = None) -> np.ndarray:
    """Layer planes from breaks[0] to breaks[-1] through every break, mm.

    Inside each piece the layers grow geometrically (factor ``growth``) from ``dz_min`` at each end
    that is a graded break (``graded[i]`` for ``breaks[i]``; all by default: a notch edge
    concentrates strain there) up to ``dz_max``.
    """
    graded = [True] * len(breaks) if graded is None else list(graded)
    out = [float(breaks[0])]
    for i, (z0, z1) in enumerate(zip(breaks[:-1], breaks[1:])):
        length = z1 - z0
        ends = int(graded[i]) + int(graded[i + 1])
        ramp: list[float] = []
        d, s = min(dz_min, dz_max), 0.0
        # graded layers from each graded end while at least one full layer's room is left between
        while ends and ends * (s + d) + d <= length:
            ramp.append(d)
            s += d
            d = min(d * growth, dz_max)
        rest = length - ends * s
        m = max(1, int(math.ceil(rest / dz_max - 1e-9)))
        steps = (ramp if graded[i] else []) + [rest / m] * m + (ramp[::-1] if graded[i + 1] else [])
        zs = z0 + np.cumsum(steps)
        zs[-1] = z1
        out += list(zs)
    return np.array(out)


def sweep(sec: SectionMesh, z_planes: np.ndarray, notch: tuple[float, float], removed=None) -> CellMesh:
    """Sweep the section mesh through the layers; over ``notch`` = (z0, z1) drop the removed triangles.

    ``removed``, when given, replaces that rule: a callable of a layer's mid-plane z (mm) returning the
    (m,) mask of triangles that layer leaves out (several cuts along the cell, e.g. a transmission's).
    Nodes of the removed triangles that no kept tetrahedron uses are dropped, so the mesh has no
    floating nodes.
    """
    P2, T2 = sec.points, sec.triangles
    n2, nl = len(P2), len(z_planes) - 1
    mids = 0.5 * (z_planes[:-1] + z_planes[1:])
    in_notch = (mids > notch[0]) & (mids < notch[1])
    # prism → 3 tets: sort each triangle's nodes, split by the vertex-order rule
    a, b, c = np.sort(T2, axis=1).T
    tets = []
    for layer in range(nl):
        if removed is not None:
            keep = ~np.asarray(removed(float(mids[layer])), dtype=bool)
        else:
            keep = ~sec.removed if in_notch[layer] else np.ones(len(T2), dtype=bool)
        lo, hi = layer * n2, (layer + 1) * n2
        A0, B0, C0 = a[keep] + lo, b[keep] + lo, c[keep] + lo
        A1, B1, C1 = a[keep] + hi, b[keep] + hi, c[keep] + hi
        tets += [np.stack([A0, B0, C0, A1]), np.stack([B0, C0, A1, B1]), np.stack([C0, A1, B1, C1])]
    T = np.concatenate(tets, axis=1)
    P = np.empty((3, n2 * (nl + 1)))
    P[0] = np.tile(P2[:, 0], nl + 1)
    P[1] = np.tile(P2[:, 1], nl + 1)
    P[2] = np.repeat(z_planes, n2)
    alive = np.zeros(P.shape[1], dtype=bool)
    alive[T.ravel()] = True
    new = np.cumsum(alive) - 1
    P, T = P[:, alive], new[T]
    # positive orientation
    v = P[:, T]
    det = np.einsum("ij,ij->j", np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0], axis=0), v[:, 3] - v[:, 0])
    neg = det < 0
    T[:, neg] = T[:, neg][[0, 2, 1, 3]]
    return CellMesh(points=P, tets=np.ascontiguousarray(T), z_planes=np.asarray(z_planes), half=sec.half)

"""Verify a tube's laser files against its mesh: every cut the DXF and the G-code make is an opening
of the mesh, at the same place, as long and as wide, and every opening of the mesh is cut (C611).

The laser files and the meshes are made by separate code from the same design; a cut placed in one
and not the other (a frame shift, a missing pattern) passes every check that looks at one of them
alone. Here both are read back as the lab gets them and compared in the laser's unwrapped frame of
that tube (:mod:`cppr_fab.fabrication.laser.job`): X mm from the tube's proximal end, Y mm along
the outer perimeter from the seam.

* **Mesh** (design frame, the mesh the STL is a rigid motion of, C610): between two consecutive
  distinct vertex heights every cutter is a prism, so the section is constant there. One slice per
  such interval (trimesh, :func:`cppr_fab.fabrication.verify.slice_segments`) gives the outer
  boundary: the slice segments on the outer polygon's sides (distance from the axis = the sides'
  apothem, counter-clockwise). Where that boundary stops and the section turns inward a cut begins;
  where it resumes, the cut ends (a boundary leaving outward is a print ridge, not a cut). An
  opening is a run of consecutive intervals with the same gap: X from its first interval's lower
  height to its last one's upper height (less the tube's proximal end), Y at the gap's middle and
  the arc its perimeter length (r₁·Δψ on a circle, the polygon's perimeter otherwise).
* **DXF** (ezdxf): each CUT polyline's bounding box; a notch split at the seam is joined again from
  its pieces along Y = 0 and Y = P. The outline is the notch shrunk by the electropolish allowance e
  on every edge, so the box grows by e on each side.
* **G-code**: a small modal reader of the program's own words; a burn is the G1 moves between
  beam-on and beam-off, its points' box is the beam centre's. Marks (burns along X only, no extent
  in Y) are left out. The kerf removes half a kerf k beyond the beam centre, so the box grows by
  e + k.

The outlines' straight edges reach the box's sides (fillets end on them, and flattened fillets end
on their tangent points), so the boxes are exact.

Tessellation bound. The cutters' ends are planes z = z_j and z_j + h, kept exactly by the
booleans, so X, lengths and both file boxes agree to float rounding: :data:`ROUNDING` of the part's
size, plus half a unit of the G-code's last decimal (X 5e-5 mm; the rotary word 5e-5 ° = P·5e-5/360
mm of surface, or 5e-5 mm as Y) on each edge. Radial cuts and every cut of square and hexagon tubes
are exact around the tube too: a radial cutter's sides are half-planes through the axis, so the
opening's ends lie on the rays at the cut's exact angles, and polygon outlines are exact. A flat
cut on a circle meets the inscribed polygon, whose sides lie between the apothem a = r₁ cos(π/n)
and r₁ (n = :func:`cppr_fab.model.outline.circle_segments`, sagitta r₁ − a ≤ ``chord_mm``). Its
edge, the line at distance c = r₁ cos θ from the axis (θ the exact half-angle of the opening, from
the laser's arc 2 r₁ θ; c < 0 past the axis), meets a side at a radius ρ ∈ [a, r₁], at the angle
arccos(c/ρ), monotonic in ρ; so each end of the opening lies within
δ = r₁ |θ − arccos(clip(c/a, −1, 1))| of the exact one: the arc within 2δ and its centre within δ.
"""

from __future__ import annotations

import io
import math
import re
from dataclasses import dataclass

import numpy as np
import trimesh

from cppr_fab.fabrication.laser.contours import perimeter_position
from cppr_fab.fabrication.laser.dialects import PIERCE_CODE
from cppr_fab.fabrication.laser.gcode import DECIMALS
from cppr_fab.fabrication.laser.settings import LaserSettings, laser_settings
from cppr_fab.fabrication.placement import tube_span
from cppr_fab.fabrication.verify import ROUNDING, slice_segments
from cppr_fab.model.outline import outer_polygon
from cppr_fab.model.values import Design, TubeSection

__all__ = ["FileCheck", "LaserVerification", "Opening", "dxf_openings", "gcode_openings", "match",
           "mesh_openings", "verify_laser_files"]


@dataclass(frozen=True)
class Opening:
    """A cut through the outer surface in the unwrapped frame of its tube, mm: X from x0 to x1, Y
    centre ``y`` in [0, P) and the removed perimeter ``arc``."""

    x0: float
    x1: float
    y: float
    arc: float


@dataclass(frozen=True)
class FileCheck:
    """One laser file against the mesh: cuts read, cuts matched to an opening, and the worst
    quantity ("x0", "x1", "length", "y", "arc") as its deviation, bound (mm) and the cut's X."""

    file: str
    cuts: int
    matched: int
    quantity: str
    deviation_mm: float
    bound_mm: float
    x_mm: float
    problems: tuple[str, ...] = ()

    @property
    def share(self) -> float:
        """Worst deviation as a share of its bound (1 = at the bound); inf with unmatched cuts."""
        if self.problems:
            return math.inf
        return self.deviation_mm / self.bound_mm if self.bound_mm > 0 else 0.0

    def to_dict(self) -> dict:
        return {"file": self.file, "cuts": self.cuts, "matched": self.matched,
                "worst": {"quantity": self.quantity, "deviation_mm": self.deviation_mm, "bound_mm": self.bound_mm,
                          "x_mm": self.x_mm}, "problems": list(self.problems)}


@dataclass(frozen=True)
class LaserVerification:
    """What :func:`verify_laser_files` found for one tube."""

    tube: str
    openings: int
    files: tuple[FileCheck, ...]

    @property
    def problems(self) -> tuple[str, ...]:
        return tuple(p for f in self.files for p in f.problems)

    @property
    def holds(self) -> bool:
        return not self.problems and all(f.share <= 1.0 for f in self.files)

    def to_dict(self) -> dict:
        return {"holds": self.holds, "mesh_openings": self.openings, "files": [f.to_dict() for f in self.files]}


# --------------------------------------------------------------------------- the mesh


def _heights(z: np.ndarray, tol: float) -> np.ndarray:
    """Distinct vertex heights, mm: sorted, merged where closer than ``tol`` (float noise)."""
    z = np.sort(z)
    return z[np.concatenate([[True], np.diff(z) > tol])]


def _angle(a: np.ndarray, tol: float) -> np.ndarray:
    """atan2 of points (rad) in [−π, π − tol): the point (−r, ±0) gets −π whatever the zero's sign."""
    t = np.arctan2(a[:, 1], a[:, 0])
    return np.where(t >= math.pi - tol, t - 2 * math.pi, t)


def mesh_openings(mesh: trimesh.Trimesh, section: TubeSection, chord_mm: float, z0: float,
                  seam_deg: float) -> tuple[Opening, ...]:
    """The openings of a tube mesh (design frame, its proximal end at z = z0) through the outer
    surface, base to tip (module docstring)."""
    poly = outer_polygon(section, chord_mm)
    edge = np.roll(poly, -1, axis=0) - poly
    apothem = float(np.min(np.abs(poly[:, 0] * edge[:, 1] - poly[:, 1] * edge[:, 0]) / np.hypot(*edge.T)))
    r_max = float(np.max(np.hypot(*poly.T)))
    v, f = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    tol = ROUNDING * (r_max + float(np.abs(v[:, 2]).max()))
    zs = _heights(v[:, 2], tol)
    if len(zs) < 2:
        return ()
    planes = 0.5 * (zs[:-1] + zs[1:])
    # the outer surface: faces on the outer polygon's sides (axial, outward, at the apothem); only
    # they are sliced, and faces reaching beyond the outline are print ridges
    radius = np.hypot(v[:, 0], v[:, 1])[f]
    beyond = (radius > r_max + tol).any(axis=1)
    on_side = np.flatnonzero((radius >= apothem - tol).all(axis=1))
    tri = v[f[on_side]]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.linalg.norm(n, axis=1)[:, None]
    side = (np.abs(n[:, 2]) <= 1e-9) & (np.abs(n[:, 0] * tri[:, 0, 0] + n[:, 1] * tri[:, 0, 1] - apothem) <= tol)
    on_side = on_side[side]
    p, q, k = slice_segments(trimesh.Trimesh(v, f[on_side], process=False, validate=False), planes)
    t_tol = 2 * tol / apothem
    tp, tq = _angle(p, t_tol), _angle(q, t_tol)
    order = np.lexsort((tp, k))
    p, q, k, tp, tq = p[order], q[order], k[order], tp[order], tq[order]
    # each slice's outer segments in angular order; the next one of the last is the slice's first
    first = np.flatnonzero(np.concatenate([[True], k[1:] != k[:-1]]))
    nxt = np.arange(1, len(k) + 1)
    nxt[np.concatenate([first[1:], [len(k)]]) - 1] = first
    gap = np.flatnonzero(np.hypot(*(p[nxt] - q).T) > tol)
    b_ang, e_ang, gk = tq[gap], tp[nxt[gap]], k[gap]
    if beyond.any():  # a gap bridged by material beyond the outline is covered by a ridge
        rp, rq, rk = slice_segments(trimesh.Trimesh(v, f[beyond], process=False, validate=False), planes)
        r_ang = _angle(0.5 * (rp + rq), t_tol)
        ridge = np.array([np.any((rk == kk) & (np.mod(r_ang - b, 2 * math.pi) < np.mod(e - b, 2 * math.pi)))
                          for b, e, kk in zip(b_ang, e_ang, gk)], dtype=bool)
        b_ang, e_ang, gk = b_ang[~ridge], e_ang[~ridge], gk[~ridge]
    P = section.circumference
    if section.shape == "circle":
        r1 = section.od / 2
        s0, s1 = np.mod(r1 * b_ang, P), np.mod(r1 * e_ang, P)
    else:
        s0 = np.array([perimeter_position(section, float(a)) for a in b_ang])
        s1 = np.array([perimeter_position(section, float(a)) for a in e_ang])
    arcs = np.mod(s1 - s0, P)
    y_seam = perimeter_position(section, math.radians(seam_deg))
    # runs of consecutive slices with the same gap are one opening
    done: list[list] = []
    running: list[list] = []  # [first plane, last plane, s0, arc]
    for plane in np.unique(gk):
        kept = []
        for a0, arc in zip(s0[gk == plane], arcs[gk == plane]):
            for r in running:
                if r[1] == plane - 1 and abs((r[2] - a0 + P / 2) % P - P / 2) <= tol and abs(r[3] - arc) <= tol:
                    r[1] = plane
                    kept.append(r)
                    break
            else:
                kept.append([plane, plane, a0, arc])
        done += [r for r in running if all(r is not c for c in kept)]
        running = kept
    done += running
    out = [Opening(x0=float(zs[a] - z0), x1=float(zs[b + 1] - z0), y=float((a0 + arc / 2 - y_seam) % P),
                   arc=float(arc)) for a, b, a0, arc in done]
    return tuple(sorted(out, key=lambda o: (o.x0, o.y)))


# --------------------------------------------------------------------------- the files


def _box_opening(x0, x1, y0, y1, P, grow) -> Opening:
    return Opening(x0=x0 - grow, x1=x1 + grow, y=((y0 + y1) / 2) % P, arc=y1 - y0 + 2 * grow)


def _cut_polylines(data: bytes) -> list[np.ndarray]:
    """(N, 2) vertices of every closed polyline on layer CUT in the ENTITIES section of a DXF:
    R2010 LWPOLYLINEs (codes 10/20 of the entity) and R12 POLYLINEs (their VERTEX entities up to
    SEQEND). Read from ezdxf's tag stream (ezdxf's low-level reader) rather than a loaded document:
    the check runs in every build and needs only these coordinates."""
    from ezdxf.lldxf.tagger import ascii_tags_loader

    out: list[np.ndarray] = []
    section = entity = None
    layer, pts, poly = None, [], None  # poly: the open R12 POLYLINE's vertices (its layer is CUT)

    def close_entity():
        nonlocal poly
        if entity == "LWPOLYLINE" and layer == "CUT" and pts:
            out.append(np.asarray(pts, dtype=float))
        elif entity == "POLYLINE":
            poly = [] if layer == "CUT" else None
        elif entity == "VERTEX" and poly is not None and pts:
            poly.append(pts[0])

    text = data.decode("utf-8", errors="replace")
    # only the ENTITIES section matters: hand the tag reader that part (headers and tables are most
    # of an R2010 file), or the whole file when the section is not found
    head = re.search(r"^[ \t]*2\r?\nENTITIES\r?\n", text, flags=re.M)
    if head:
        tail = re.compile(r"^[ \t]*0\r?\nENDSEC\r?$", flags=re.M).search(text, head.end())
        text = "  0\nSECTION\n" + text[head.start():tail.end() if tail else len(text)] + "\n"
    for tag in ascii_tags_loader(io.StringIO(text)):
        code, value = tag.code, tag.value
        if code == 0:
            close_entity()
            if value == "SEQEND" and poly is not None:
                out.append(np.asarray(poly, dtype=float))
                poly = None
            if value == "ENDSEC":
                section = None
            entity, layer, pts = value, None, []
        elif code == 2 and entity == "SECTION":
            section = value
        elif section != "ENTITIES":
            continue
        elif code == 8:
            layer = value
        elif code == 10:
            pts.append([float(value), math.nan])
        elif code == 20 and pts:
            pts[-1][1] = float(value)
    return out


def dxf_openings(data: bytes, P: float, grow: float, tol: float) -> tuple[Opening, ...]:
    """Openings of a flat-pattern DXF: CUT polylines' boxes, seam-split pieces joined, each grown
    by ``grow`` (the electropolish allowance) on every side, mm."""
    boxes = [(xy[:, 0].min(), xy[:, 0].max(), xy[:, 1].min(), xy[:, 1].max()) for xy in _cut_polylines(data)]
    # a notch split at the seam: a piece ending at Y = P and one starting at Y = 0, same X range
    low = {i for i, b in enumerate(boxes) if abs(b[2]) <= tol}
    out, used = [], set()
    for i, b in enumerate(boxes):
        if abs(b[3] - P) <= tol:
            for j in sorted(low - used - {i}):
                c = boxes[j]
                if abs(c[0] - b[0]) <= tol and abs(c[1] - b[1]) <= tol:
                    used |= {i, j}
                    out.append(_box_opening(b[0], b[1], b[2], P + c[3], P, grow))
                    break
    out += [_box_opening(*b, P, grow) for i, b in enumerate(boxes) if i not in used]
    return tuple(sorted(out, key=lambda o: (o.x0, o.y)))


def gcode_openings(text: str, P: float, s: LaserSettings, grow: float, tol: float) -> tuple[Opening, ...]:
    """Openings of a rotary program: each burn's beam-centre box (G1 moves between beam-on and
    beam-off), burns with no extent in Y (marks) left out, grown by ``grow`` (electropolish plus
    half a kerf) on every side, mm.

    The program is read block by block, words separated by spaces as cppr-fab writes them:
    parenthesised comments dropped, G0/G1 modal, positions absolute (G90, the start block)."""
    rotary = s.rotary_axis
    scale = P / 360.0 if rotary == "A" else 1.0
    on_codes = {s.laser_on_code, PIERCE_CODE}
    x = r = None
    motion, on = 0, False
    burns: list[list[tuple[float, float]]] = []
    burn = None
    for raw in text.splitlines():
        line = re.sub(r"\([^()]*\)", "", raw) if "(" in raw else raw
        nx, nr = x, r
        for word in line.split():
            letter, value = word[0], word[1:]
            if letter == "G":
                if value in ("0", "1"):
                    motion = int(value)
            elif letter == "M":
                code = f"M{int(value)}"
                if code == s.laser_off_code:
                    on, burn = False, None
                elif code in on_codes:
                    on = True
            elif letter == "X":
                nx = float(value)
            elif letter == rotary:
                nr = float(value) * scale
        if (nx, nr) != (x, r):
            if on and motion == 1 and x is not None and r is not None:
                if burn is None:
                    burn = [(x, r)]
                    burns.append(burn)
                burn.append((nx, nr))
            x, r = nx, nr
    out = []
    for b in burns:
        a = np.asarray(b, dtype=float)
        (x0, y0), (x1, y1) = a.min(axis=0), a.max(axis=0)
        if y1 - y0 > tol:
            out.append(_box_opening(x0, x1, y0, y1, P, grow))
    return tuple(sorted(out, key=lambda o: (o.x0, o.y)))


# --------------------------------------------------------------------------- comparison


def _flat_circle_bound(section: TubeSection, chord_mm: float, arc: float) -> float:
    """δ, mm: how far an end of a flat cut's opening on a circle's inscribed polygon may lie from
    the exact circle's (module docstring); arc is the exact removed arc 2 r₁ θ."""
    r1 = section.od / 2
    n = len(outer_polygon(section, chord_mm))
    a = r1 * math.cos(math.pi / n)
    theta = min(arc / (2 * r1), math.pi)
    c = r1 * math.cos(theta)
    return r1 * abs(theta - math.acos(max(-1.0, min(1.0, c / a))))


def match(cuts, openings, P: float, bound_x: float, bound_y, name: str) -> FileCheck:
    """Pair every cut with the opening that holds its centre (nearest first, each opening once) and
    compare. ``bound_y(cut)`` gives the (centre, arc) bounds of a cut, mm."""
    m = np.array([(o.x0, o.x1, o.y, o.arc) for o in openings], dtype=float).reshape(-1, 4)
    c = np.array([(o.x0, o.x1, o.y, o.arc) for o in cuts], dtype=float).reshape(-1, 4)
    xm = 0.5 * (c[:, 0] + c[:, 1])
    dy = np.abs((m[None, :, 2] - c[:, None, 2] + P / 2) % P - P / 2)
    hold = (m[None, :, 0] <= xm[:, None]) & (xm[:, None] <= m[None, :, 1]) & (dy <= m[None, :, 3] / 2)
    dist = np.where(hold, np.hypot(dy, 0.5 * (m[None, :, 0] + m[None, :, 1]) - xm[:, None]), np.inf)
    pick = np.full(len(c), -1)
    taken = np.zeros(len(m), dtype=bool)
    for i in np.argsort(dist.min(axis=1, initial=np.inf), kind="stable"):  # surest pairs first
        row = np.where(taken, np.inf, dist[i])
        j = int(np.argmin(row)) if len(row) else 0
        if len(row) and math.isfinite(row[j]):
            pick[i], taken[j] = j, True
    problems = [f"{name}: the cut at X {c[i, 0]:.4f}-{c[i, 1]:.4f} mm, Y {c[i, 2]:.4f} mm has no opening there "
                "in the mesh" for i in np.flatnonzero(pick < 0)]
    problems += [f"{name}: the mesh's opening at X {m[j, 0]:.4f}-{m[j, 1]:.4f} mm, Y {m[j, 2]:.4f} mm is not cut"
                 for j in np.flatnonzero(~taken)]
    ok = np.flatnonzero(pick >= 0)
    worst = ("x0", 0.0, bound_x, 0.0)
    if len(ok):
        a, b = c[ok], m[pick[ok]]
        by, barc = np.array([bound_y(cuts[i]) for i in ok]).T
        dev = {"x0": (np.abs(a[:, 0] - b[:, 0]), np.full(len(ok), bound_x)),
               "x1": (np.abs(a[:, 1] - b[:, 1]), np.full(len(ok), bound_x)),
               "length": (np.abs((a[:, 1] - a[:, 0]) - (b[:, 1] - b[:, 0])), np.full(len(ok), 2 * bound_x)),
               "y": (dy[ok, pick[ok]], by), "arc": (np.abs(a[:, 3] - b[:, 3]), barc)}
        q = max(dev, key=lambda key: float(np.max(dev[key][0] / dev[key][1])))
        i = int(np.argmax(dev[q][0] / dev[q][1]))
        worst = (q, float(dev[q][0][i]), float(dev[q][1][i]), float(a[i, 0]))
    return FileCheck(file=name, cuts=len(c), matched=len(ok), quantity=worst[0], deviation_mm=worst[1],
                     bound_mm=worst[2], x_mm=worst[3], problems=tuple(problems))


def verify_laser_files(design: Design, tube: str, mesh: trimesh.Trimesh, files: dict[str, bytes]) -> LaserVerification:
    """Compare ``tube``'s laser files (name → bytes: ``*.dxf`` read as DXF, ``*.nc`` as G-code) with
    its mesh in the design frame; see the module docstring for what is compared and the bounds."""
    s = laser_settings(design)
    section = (design.outer if tube == "outer" else design.inner).section
    P = section.circumference
    z0, z1 = tube_span(design, tube)
    openings = mesh_openings(mesh, section, design.chord_mm, z0, s.seam_angle_deg)
    size = z1 - z0 + section.od
    rounding = ROUNDING * size

    def around(extra: float):
        """(centre, arc) bounds of a cut on this tube, file rounding ``extra`` per edge included."""
        def bound(c: Opening) -> tuple[float, float]:
            d = (_flat_circle_bound(section, design.chord_mm, c.arc)
                 if design.cut == "flat" and section.shape == "circle" else 0.0)
            return d + extra + rounding, 2 * (d + extra) + rounding
        return bound

    half = 0.5 * 10.0 ** -DECIMALS  # half a unit of the G-code's last decimal
    checks = []
    for name in sorted(files):
        if name.endswith(".dxf"):
            cuts = dxf_openings(files[name], P, s.electropolish_mm, rounding)
            checks.append(match(cuts, openings, P, rounding, around(0.0), name))
        elif name.endswith(".nc"):
            text = files[name].decode("utf-8")
            cuts = gcode_openings(text, P, s, s.electropolish_mm + s.kerf_mm / 2, rounding)
            per_y = half * (P / 360.0 if s.rotary_axis == "A" else 1.0)
            checks.append(match(cuts, openings, P, half + rounding, around(per_y), name))
    return LaserVerification(tube=tube, openings=len(openings), files=tuple(checks))

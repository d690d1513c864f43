"""A solid stacked from z-prisms, built face by face: the B-rep of a printed tube without 3D booleans.

Every feature of a printed tube (stock, notch cutters, transmission cutters, ridges) is a prism along
the tube axis z, so the tube is a stack of slabs [z_k, z_k+1] of constant section S_k (a planar
region bounded by lines and circular arcs, from small 2D booleans). Its boundary, design frame, mm:

* each slab's walls: every edge of S_k swept from z_k to z_k+1 (a plane for a line, a true cylinder
  for an arc);
* at each z_k the symmetric difference of S_k-1 and S_k (a notch's end walls, a ridge's ends); S_0
  and the last section close the ends.

At each z_k every edge (a wall's bottom or top, a cap's) is split at every vertex of the sections and
the difference meeting there, so the edges at one z are the pieces between consecutive vertices on
their curves: each piece is made once and shared by the two faces it bounds, and the faces make a
closed shell as they are made, without sewing (sewing 200 notches' faces cost more than building them).
Each curve is held in one frame (a circle's angle from +x about +z, a line's own direction), so every
face that meets a piece reads it with the same parameter.

OpenCASCADE is imported inside the functions: this module loads without the extra.
"""

from __future__ import annotations

import math

__all__ = ["Slab", "faces", "sewn", "stacked_solid"]

# Modelling tolerance of the new edges and faces, mm.
_TOL = 1e-9
# Points closer than this are one vertex, and a vertex this close to a curve lies on it, mm: the 2D
# booleans place their vertices on both curves to ~1e-9 mm; features are ≥ 1e-6 mm apart
# (step_print._GAP).
_ON = 1e-7


class Slab:
    """z from ``za`` to ``zb`` (mm) of the section ``key`` (any hashable naming one section)."""

    __slots__ = ("za", "zb", "key")

    def __init__(self, za: float, zb: float, key) -> None:
        self.za, self.zb, self.key = za, zb, key


def faces(shape) -> list:
    """The faces of ``shape`` in the order OpenCASCADE explores them."""
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    out, ex = [], TopExp_Explorer(shape, TopAbs_FACE)
    while ex.More():
        out.append(TopoDS.Face(ex.Current()))
        ex.Next()
    return out


class _Curves:
    """The distinct lines and circles of the sections, each in one frame: a circle (centre, radius)
    by its angle from +x about +z, a line by its first-seen direction from its point nearest the
    origin."""

    def __init__(self) -> None:
        self.items: list[tuple] = []  # ("c", cx, cy, r) or ("l", ox, oy, dx, dy)

    def index(self, adaptor) -> int:
        from OCP.GeomAbs import GeomAbs_Circle, GeomAbs_Line

        kind = adaptor.GetType()
        if kind == GeomAbs_Circle:
            c = adaptor.Circle()
            p = c.Location()
            item = ("c", p.X(), p.Y(), c.Radius())
            for k, o in enumerate(self.items):
                if o[0] == "c" and math.hypot(o[1] - item[1], o[2] - item[2]) < _ON and abs(o[3] - item[3]) < _ON:
                    return k
        elif kind == GeomAbs_Line:
            ln = adaptor.Line()
            p, d = ln.Location(), ln.Direction()
            dx, dy = d.X(), d.Y()
            s = p.X() * dx + p.Y() * dy
            ox, oy = p.X() - s * dx, p.Y() - s * dy
            for k, o in enumerate(self.items):
                if o[0] == "l" and abs(o[3] * dy - o[4] * dx) < 1e-12 and abs((ox - o[1]) * o[4] - (oy - o[2]) * o[3]) < _ON:
                    return k
            item = ("l", ox, oy, dx, dy)
        else:
            raise ValueError("a stacked section's edges must be lines or circles")
        self.items.append(item)
        return len(self.items) - 1

    def param(self, k: int, x: float, y: float) -> float:
        o = self.items[k]
        if o[0] == "c":
            return math.atan2(y - o[2], x - o[1])
        return (x - o[1]) * o[3] + (y - o[2]) * o[4]

    def point(self, k: int, t: float) -> tuple[float, float]:
        o = self.items[k]
        if o[0] == "c":
            return o[1] + o[3] * math.cos(t), o[2] + o[3] * math.sin(t)
        return o[1] + t * o[3], o[2] + t * o[4]

    def on(self, k: int, x: float, y: float) -> bool:
        o = self.items[k]
        if o[0] == "c":
            return abs(math.hypot(x - o[1], y - o[2]) - o[3]) < _ON
        return abs((x - o[1]) * o[4] - (y - o[2]) * o[3]) < _ON

    def geom(self, k: int, z: float):
        """The curve at height z in its frame, a Geom_Circle or Geom_Line."""
        from OCP.Geom import Geom_Circle, Geom_Line
        from OCP.gp import gp_Ax2, gp_Circ, gp_Dir, gp_Pnt

        o = self.items[k]
        if o[0] == "c":
            return Geom_Circle(gp_Circ(gp_Ax2(gp_Pnt(o[1], o[2], z), gp_Dir(0, 0, 1), gp_Dir(1, 0, 0)), o[3]))
        return Geom_Line(gp_Pnt(o[1], o[2], z), gp_Dir(o[3], o[4], 0.0))

    def surface(self, k: int):
        """The wall of the curve swept along z: (u, v) = (the curve's parameter, z), normal to the
        right of the curve's direction (outward of a circle)."""
        from OCP.Geom import Geom_CylindricalSurface, Geom_Plane
        from OCP.gp import gp_Ax3, gp_Dir, gp_Pnt

        o = self.items[k]
        if o[0] == "c":
            return Geom_CylindricalSurface(gp_Ax3(gp_Pnt(o[1], o[2], 0), gp_Dir(0, 0, 1), gp_Dir(1, 0, 0)), o[3])
        return Geom_Plane(gp_Ax3(gp_Pnt(o[1], o[2], 0), gp_Dir(o[4], -o[3], 0), gp_Dir(o[3], o[4], 0)))


class _Run:
    """A boundary edge of a planar face as its curve, the parameter interval [ta, tb] in the curve's
    frame and whether the face's boundary runs it forward (with the face's material on its left seen
    from +z)."""

    __slots__ = ("curve", "ta", "tb", "forward", "closed")

    def __init__(self, curve, ta, tb, forward, closed):
        self.curve, self.ta, self.tb, self.forward, self.closed = curve, ta, tb, forward, closed


def _wires(face, curves: _Curves) -> list[list[_Run]]:
    """The planar face's wires as runs, in order along its boundary seen from +z (material on the
    left)."""
    from OCP.BRep import BRep_Tool
    from OCP.BRepAdaptor import BRepAdaptor_Curve, BRepAdaptor_Surface
    from OCP.BRepTools import BRepTools_WireExplorer
    from OCP.GeomAbs import GeomAbs_Circle
    from OCP.TopAbs import TopAbs_FORWARD, TopAbs_REVERSED, TopAbs_WIRE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    fwd = TopoDS.Face(face.Oriented(TopAbs_FORWARD))
    up = BRepAdaptor_Surface(fwd).Plane().Axis().Direction().Z() > 0
    out = []
    ex = TopExp_Explorer(fwd, TopAbs_WIRE)
    while ex.More():
        runs = []
        we = BRepTools_WireExplorer(TopoDS.Wire(ex.Current()), fwd)
        while we.More():
            edge = we.Current()
            a = BRepAdaptor_Curve(edge)
            k = curves.index(a)
            f, l = a.FirstParameter(), a.LastParameter()
            p0, p1 = a.Value(f), a.Value(l)
            along = edge.Orientation() != TopAbs_REVERSED  # the boundary runs the edge from f to l
            if not up:
                along = not along
            if a.GetType() == GeomAbs_Circle:
                natural = a.Circle().Axis().Direction().Z() > 0  # f to l counter-clockwise about +z
                ccw = natural == along
                start = p0 if natural else p1  # where the counter-clockwise sweep begins
                ta = curves.param(k, start.X(), start.Y())
                runs.append(_Run(k, ta, ta + (l - f), ccw, BRep_Tool.IsClosed_s(edge)))
            else:
                t0, t1 = curves.param(k, p0.X(), p0.Y()), curves.param(k, p1.X(), p1.Y())
                runs.append(_Run(k, min(t0, t1), max(t0, t1), (t1 > t0) == along, False))
            we.Next()
        out.append(runs if up else [r for r in reversed(runs)])
        ex.Next()
    return out


class _Meeting:
    """The vertices where two sections meet (their own and their difference's), one representative
    point each."""

    def __init__(self, shapes) -> None:
        from OCP.BRep import BRep_Tool
        from OCP.TopAbs import TopAbs_VERTEX
        from OCP.TopExp import TopExp_Explorer
        from OCP.TopoDS import TopoDS

        self.points: list[tuple[float, float]] = []
        for s in shapes:
            ex = TopExp_Explorer(s, TopAbs_VERTEX)
            while ex.More():
                p = BRep_Tool.Pnt_s(TopoDS.Vertex(ex.Current()))
                if self.find(p.X(), p.Y()) is None:
                    self.points.append((p.X(), p.Y()))
                ex.Next()

    def find(self, x: float, y: float) -> int | None:
        for k, (px, py) in enumerate(self.points):
            if abs(px - x) < _ON and abs(py - y) < _ON:
                return k
        return None

    def chain(self, curves: _Curves, run: _Run) -> list[tuple[float, int]]:
        """The run's interval split at every vertex on it: [(t, vertex)] from ta to tb."""
        c = curves.items[run.curve]
        ends = []
        for t in (run.ta, run.tb):  # the run's own ends: the nearest vertex (on its line to ~1e-7 mm)
            x, y = curves.point(run.curve, t)
            d, k = min((math.hypot(px - x, py - y), k) for k, (px, py) in enumerate(self.points))
            if d > 10 * _ON:
                raise ValueError("a section's vertex is missing where it meets its neighbour")
            ends.append(k)
        inner = []
        for k, (x, y) in enumerate(self.points):
            if k in ends or not curves.on(run.curve, x, y):
                continue
            t = curves.param(run.curve, x, y)
            if c[0] == "c":
                t += 2 * math.pi * math.floor((run.ta - t) / (2 * math.pi) + 1.0)
                eps = _ON / c[3]
            else:
                eps = _ON
            if run.ta + eps < t < run.tb - eps:
                inner.append((t, k))
        return [(run.ta, ends[0]), *sorted(inner), (run.tb, ends[1])]


class _Builder:
    """The shared vertices and edges of the shell: a vertex per (z index, meeting vertex), a
    horizontal edge per (z index, curve, from vertex, to vertex) running the curve forward, a
    vertical one per (slab, bottom vertex)."""

    def __init__(self, curves: _Curves) -> None:
        from OCP.BRep import BRep_Builder
        from OCP.TopLoc import TopLoc_Location

        self.curves, self.b, self.loc = curves, BRep_Builder(), TopLoc_Location()
        self.vertices: dict = {}
        self.edges: dict = {}
        self.uses: dict = {}

    def vertex(self, iz: int, z: float, meeting: _Meeting, k: int):
        from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeVertex
        from OCP.gp import gp_Pnt

        key = (iz, k)
        if key not in self.vertices:
            x, y = meeting.points[k]
            self.vertices[key] = BRepBuilderAPI_MakeVertex(gp_Pnt(x, y, z)).Vertex()
        return self.vertices[key]

    def piece(self, iz: int, z: float, meeting: _Meeting, curve: int, a: tuple, b: tuple):
        """The edge at z on ``curve`` from vertex a to b, parameters (t, vertex), run forward, and how
        much its own parameter is below a's t (a whole turn when another face made it past 2π)."""
        from OCP.BRep import BRep_Tool
        from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge

        key = (iz, curve, a[1], b[1])
        if key not in self.edges:
            va = self.vertex(iz, z, meeting, a[1])
            vb = va if a[1] == b[1] else self.vertex(iz, z, meeting, b[1])
            edge = BRepBuilderAPI_MakeEdge(self.curves.geom(curve, z), va, vb, a[0], b[0]).Edge()
            # OpenCASCADE moves a circle's range into [0, 2π): the edge's own first parameter
            self.edges[key] = (edge, BRep_Tool.Range_s(edge)[0])
        self.uses[key] = self.uses.get(key, 0) + 1
        edge, t0 = self.edges[key]
        return edge, a[0] - t0

    def upright(self, slab: int, za: float, zb: float, bottom, top):
        """The vertical edge of slab ``slab`` from (meeting, vertex) ``bottom`` at za to ``top`` at zb."""
        from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge
        from OCP.Geom import Geom_Line
        from OCP.gp import gp_Dir, gp_Pnt

        key = ("v", slab, bottom[1])
        if key not in self.edges:
            x, y = bottom[0].points[bottom[1]]
            va = self.vertex(slab, za, *bottom)
            vb = self.vertex(slab + 1, zb, *top)
            self.edges[key] = BRepBuilderAPI_MakeEdge(Geom_Line(gp_Pnt(x, y, za), gp_Dir(0, 0, 1)), va, vb,
                                                      0.0, zb - za).Edge()
        self.uses[key] = self.uses.get(key, 0) + 1
        return self.edges[key]

    def wall(self, slab: int, run: _Run, za: float, zb: float, low: _Meeting, high: _Meeting,
             chain_low: list, chain_high: list):
        """The run swept from za to zb: its bottom and top split at the chains' vertices."""
        from OCP.Geom2d import Geom2d_Line
        from OCP.gp import gp_Dir2d, gp_Pnt2d
        from OCP.TopoDS import TopoDS_Face, TopoDS_Wire

        b, loc = self.b, self.loc
        surf = self.curves.surface(run.curve)
        wire = TopoDS_Wire()
        b.MakeWire(wire)
        bottom = [self.piece(slab, za, low, run.curve, p, q) for p, q in zip(chain_low, chain_low[1:])]
        top = [self.piece(slab + 1, zb, high, run.curve, p, q) for p, q in zip(chain_high, chain_high[1:])]
        for z, edges in ((za, bottom), (zb, top)):
            for e, shift in edges:  # u = the run's t: the edge's own t + shift
                b.UpdateEdge(e, Geom2d_Line(gp_Pnt2d(shift, z), gp_Dir2d(1.0, 0.0)), surf, loc, _TOL)
        right = self.upright(slab, za, zb, (low, chain_low[-1][1]), (high, chain_high[-1][1]))
        up_r = Geom2d_Line(gp_Pnt2d(run.tb, za), gp_Dir2d(0.0, 1.0))
        if run.closed:  # one seam: its curve at u = tb where it runs up, at u = ta where down
            left = right
            self.uses[("v", slab, chain_low[-1][1])] += 1
            b.UpdateEdge(right, up_r, Geom2d_Line(gp_Pnt2d(run.ta, za), gp_Dir2d(0.0, 1.0)), surf, loc, _TOL)
        else:
            left = self.upright(slab, za, zb, (low, chain_low[0][1]), (high, chain_high[0][1]))
            b.UpdateEdge(right, up_r, surf, loc, _TOL)
            b.UpdateEdge(left, Geom2d_Line(gp_Pnt2d(run.ta, za), gp_Dir2d(0.0, 1.0)), surf, loc, _TOL)
        for e, _ in bottom:
            b.Add(wire, e)
        b.Add(wire, right)
        for e, _ in reversed(top):
            b.Add(wire, e.Reversed())
        b.Add(wire, left.Reversed())
        wire.Closed(True)
        face = TopoDS_Face()
        b.MakeFace(face, surf, loc, _TOL)
        b.Add(face, wire)  # counter-clockwise in (u, v): the surface's normal, to the run's right
        return face if run.forward else face.Reversed()

    def cap(self, iz: int, z: float, meeting: _Meeting, wires: list, up: bool):
        """The planar face at z bounded by ``wires`` ([(run, chain)], seen from +z), normal +z if ``up``."""
        from OCP.Geom import Geom_Plane
        from OCP.gp import gp_Ax3, gp_Dir, gp_Pnt
        from OCP.TopoDS import TopoDS_Face, TopoDS_Wire

        b = self.b
        face = TopoDS_Face()
        b.MakeFace(face, Geom_Plane(gp_Ax3(gp_Pnt(0, 0, z), gp_Dir(0, 0, 1), gp_Dir(1, 0, 0))), self.loc, _TOL)
        for runs in wires:
            wire = TopoDS_Wire()
            b.MakeWire(wire)
            for run, chain in runs:
                edges = [self.piece(iz, z, meeting, run.curve, p, q)[0] for p, q in zip(chain, chain[1:])]
                for e in (edges if run.forward else [e.Reversed() for e in reversed(edges)]):
                    b.Add(wire, e)
            wire.Closed(True)
            b.Add(face, wire)
        return face if up else face.Reversed()


def stacked_solid(slabs: list[Slab], section, difference):
    """The closed solid of the ``slabs`` (consecutive, increasing z, neighbours' keys differ):
    ``section(key)`` gives a slab's section as planar faces at z = 0, ``difference(ka, kb)`` the
    planar faces (z = 0) of ka − kb and of kb − ka as two lists. The runs, meetings and chains are
    worked out once per distinct section and pair of neighbours."""
    from OCP.BRep import BRep_Builder
    from OCP.TopoDS import TopoDS_Shell, TopoDS_Solid

    curves = _Curves()
    runs: dict = {}

    def runs_of(key):  # the section's boundary runs
        if key not in runs:
            runs[key] = [r for f in faces(section(key)) for w in _wires(f, curves) for r in w]
        return runs[key]

    meetings: dict = {}

    def meeting(pair):
        if pair not in meetings:
            shapes = [section(k) for k in pair if k is not None]
            if None not in pair:
                shapes += [f for side in difference(*pair) for f in side]
            meetings[pair] = _Meeting(shapes)
        return meetings[pair]

    chains: dict = {}

    def chain(key, j, pair):
        if (key, j, pair) not in chains:
            chains[(key, j, pair)] = meeting(pair).chain(curves, runs_of(key)[j])
        return chains[(key, j, pair)]

    caps: dict = {}

    def caps_of(pair):  # [(normal up, [[(run, chain)]])] of the faces where the pair meets
        if pair not in caps:
            ka, kb = pair
            if ka is None or kb is None:  # an end: the section, facing out of the solid
                sides = [(kb is None, f) for f in faces(section(kb if ka is None else ka))]
            else:  # material below (ka − kb) faces up, above (kb − ka) down
                below, above = difference(ka, kb)
                sides = [(True, f) for f in below] + [(False, f) for f in above]
            m = meeting(pair)
            out = []
            for up, f in sides:
                wires = _wires(f, curves)
                out.append((up, [[(r, m.chain(curves, r)) for r in w] for w in wires]))
            caps[pair] = out
        return caps[pair]

    build = _Builder(curves)
    shell = TopoDS_Shell()
    bb = BRep_Builder()
    bb.MakeShell(shell)
    keys = [None] + [s.key for s in slabs] + [None]
    for k, s in enumerate(slabs):
        below, above = (keys[k], s.key), (s.key, keys[k + 2])
        low, high = meeting(below), meeting(above)
        for j, run in enumerate(runs_of(s.key)):
            bb.Add(shell, build.wall(k, run, s.za, s.zb, low, high, chain(s.key, j, below), chain(s.key, j, above)))
        for up, wires in caps_of(below):
            bb.Add(shell, build.cap(k, s.za, low, wires, up))
    last = (slabs[-1].key, None)
    for up, wires in caps_of(last):
        bb.Add(shell, build.cap(len(slabs), slabs[-1].zb, meeting(last), wires, up))
    if any(n != 2 for n in build.uses.values()):  # not seen: vertices the meetings did not match
        return sewn(faces(shell))
    shell.Closed(True)
    solid = TopoDS_Solid()
    bb.MakeSolid(solid)
    bb.Add(solid, shell)
    return solid


def sewn(face_list: list):
    """The closed solid of faces whose edges may not be shared (the fallback when a stack's edges did
    not pair up): sewn, cutting edges where they meet part-way, and oriented by classification."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeSolid, BRepBuilderAPI_Sewing
    from OCP.BRepLib import BRepLib
    from OCP.TopAbs import TopAbs_SHELL
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    sew = BRepBuilderAPI_Sewing(1e-6, True, False, True, False)
    for f in face_list:
        sew.Add(f)
    sew.Perform()
    shells = TopExp_Explorer(sew.SewedShape(), TopAbs_SHELL)
    shell = TopoDS.Shell(shells.Current())
    shells.Next()
    if shells.More() or sew.NbFreeEdges():
        raise RuntimeError("the stacked faces do not close into one shell")
    solid = BRepBuilderAPI_MakeSolid(shell).Solid()
    BRepLib.OrientClosedSolid_s(solid)
    return solid

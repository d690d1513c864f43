"""Exact B-rep solids of the tubes and their STEP files (OpenCASCADE, the optional extra ``step``).

Each tube is built in the design frame (mm; z the tube axis, z = 0 at the outer tube's proximal
end, as ``assembly.3mf``) from true surfaces, never from the mesh:

* a printed tube: (stock − cutters) ∪ ridges, a stack of z-prisms built face by face from 2D
  booleans of its sections (:mod:`cppr_fab.fabrication.step_print`, :mod:`~cppr_fab.fabrication.step_slabs`);
* a laser-cut notch (circular tubes): what the beam removes. The laser job's as-cut outline on the
  outer surface (a rounded rectangle in axial × perimeter length, the DXF's own corner fillets and
  electropolish allowance, :func:`cppr_fab.fabrication.laser.job.laser_job`) swept along the radius:
  the same outline is laid as a curve on a cylinder outside the tube and on one inside the bore
  (in the cylinder's own (angle, z) parameters, so points with equal parameters are on one radial
  line) and the two are joined by ruled surfaces. The walls of a straight edge are planes through
  the axis or planes z = const; a fillet's wall is a ruled B-spline surface;
* a robot segment's transmission cuts, the same way (laser) or turned cutters (print);
* the centreline ridges (print designs) as boxes united to the outer tube.

A laser-cut square or hexagonal tube (profile-following, ``rotary_axis: Y``) is written with the
print model's flat cutters; :func:`tube_model` names which model a tube got.

OpenCASCADE is imported inside the functions: this module loads without the extra.
"""

from __future__ import annotations

import math

from cppr_fab.fabrication.placement import tube_span
from cppr_fab.fabrication.step_print import annulus, boolean, print_tube, ridge_solids
from cppr_fab.model.values import Design

__all__ = ["STEP_EPOCH", "assembly_step_bytes", "step_available", "tube_model", "tube_shape", "tube_step_bytes"]

#: The STEP header's time stamp: fixed, so the same design gives byte-identical files.
STEP_EPOCH = "2000-01-01T00:00:00"
# Modelling tolerance, mm: far below the 1e-6 mm the geometry is checked to.
_TOL = 1e-9
# How closely a fillet's B-spline follows its exact curve on the cylinder, mm: 1e-7 mm is a
# thousandth of a laser's kerf variation and keeps a fillet to a few dozen poles (at 1e-9 the
# files are twice as large for no change a reader or a machine can see).
_CURVE_TOL = 1e-7


def step_available() -> bool:
    """Whether the ``step`` extra (OpenCASCADE's Python binding, module ``OCP``) is importable."""
    try:
        import OCP.STEPCAFControl  # noqa: F401
    except ImportError:
        return False
    return True


def tube_model(design: Design, which: str) -> str:
    """``"laser"`` when the tube's notches are cut as the laser cuts them (a laser design of circular
    tubes), else ``"print"`` (the mesh's cutters)."""
    del which  # both tubes of a design share section and method
    return "laser" if design.fabrication.method == "laser" and design.shape == "circle" else "print"


def _cyl(radius: float, u_origin: float):
    from OCP.Geom import Geom_CylindricalSurface
    from OCP.gp import gp_Ax3, gp_Dir, gp_Pnt

    ax = gp_Ax3(gp_Pnt(0, 0, 0), gp_Dir(0, 0, 1), gp_Dir(math.cos(u_origin), math.sin(u_origin), 0))
    return Geom_CylindricalSurface(ax, radius)


def _outline_edges(surf, u_origin: float, u0: float, u1: float, v0: float, v1: float, r: float, ru: float) -> list:
    """A laser cut's outline on the cylinder ``surf`` (radius R, its parametric origin turned to the
    world angle ``u_origin``) as 8 edges, counter-clockwise in (world angle u, z): [u0, u1] ×
    [v0, v1] with corners rounded by the ellipse of semi-axes ru (angle) and r (z) — a circle of
    radius r on the unwrapped surface. The straight edges are exact circles (z = const) and lines
    (u = const), each with its curve on ``surf``; a fillet is the curve on ``surf`` of that ellipse
    with a B-spline 3D curve. Zero-length edges (no fillet, or a fillet of half a side) are None.
    u0, u1 must lie in (u_origin, u_origin + 2π)."""
    from OCP.BRep import BRep_Builder
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge
    from OCP.BRepLib import BRepLib
    from OCP.Geom import Geom_Circle, Geom_Line
    from OCP.Geom2d import Geom2d_Ellipse, Geom2d_Line, Geom2d_TrimmedCurve
    from OCP.gp import gp_Ax2, gp_Ax22d, gp_Dir, gp_Dir2d, gp_Elips2d, gp_Pnt, gp_Pnt2d
    from OCP.TopLoc import TopLoc_Location
    from OCP.TopoDS import TopoDS

    R = surf.Radius()
    builder = BRep_Builder()

    def with_pcurve(curve3d, t0, t1, pcurve, reverse):
        edge = BRepBuilderAPI_MakeEdge(curve3d, t0, t1).Edge()
        builder.UpdateEdge(edge, pcurve, surf, TopLoc_Location(), _TOL)
        return TopoDS.Edge(edge.Reversed()) if reverse else edge

    def arc(v, ua, ub):  # the circle z = v from angle ua to ub, its parameter the angle from u_origin
        if abs(ub - ua) <= 1e-12:
            return None
        x = gp_Dir(math.cos(u_origin), math.sin(u_origin), 0)
        circle = Geom_Circle(gp_Ax2(gp_Pnt(0, 0, v), gp_Dir(0, 0, 1), x), R)
        pc = Geom2d_Line(gp_Pnt2d(0.0, v), gp_Dir2d(1, 0))
        ta, tb = ua - u_origin, ub - u_origin
        return with_pcurve(circle, min(ta, tb), max(ta, tb), pc, ta > tb)

    def line(u, va, vb):  # the line at angle u from z = va to vb; parameter = z
        if abs(vb - va) <= 1e-12:
            return None
        ln = Geom_Line(gp_Pnt(R * math.cos(u), R * math.sin(u), 0.0), gp_Dir(0, 0, 1))
        pc = Geom2d_Line(gp_Pnt2d(u - u_origin, 0.0), gp_Dir2d(0, 1))
        return with_pcurve(ln, min(va, vb), max(va, vb), pc, va > vb)

    def corner(cu, cv, t0):
        if r <= 0:
            return None
        cu -= u_origin
        if ru >= r:  # gp_Elips2d wants the major axis first
            el, off = gp_Elips2d(gp_Ax22d(gp_Pnt2d(cu, cv), gp_Dir2d(1, 0), gp_Dir2d(0, 1)), ru, r), 0.0
        else:
            el, off = gp_Elips2d(gp_Ax22d(gp_Pnt2d(cu, cv), gp_Dir2d(0, 1), gp_Dir2d(-1, 0)), r, ru), -math.pi / 2
        a = t0 + off
        edge = BRepBuilderAPI_MakeEdge(Geom2d_TrimmedCurve(Geom2d_Ellipse(el), a, a + math.pi / 2), surf,
                                       a, a + math.pi / 2).Edge()
        BRepLib.BuildCurves3d_s(edge, _CURVE_TOL)
        return edge

    return [arc(v0, u0 + ru, u1 - ru), corner(u1 - ru, v0 + r, -math.pi / 2), line(u1, v0 + r, v1 - r),
            corner(u1 - ru, v1 - r, 0.0), arc(v1, u1 - ru, u0 + ru), corner(u0 + ru, v1 - r, math.pi / 2),
            line(u0, v1 - r, v0 + r), corner(u0 + ru, v0 + r, math.pi)]


def _wall(a, b, fillet: bool):
    """The wall of a cut between its outline edge ``a`` on the outer cylinder and ``b`` on the bore:
    the ruled surface between them for a fillet, else the plane through both (through the axis for
    an axial edge, z = const for a circumferential one)."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge, BRepBuilderAPI_MakeFace, BRepBuilderAPI_MakeWire
    from OCP.BRepFill import BRepFill
    from OCP.TopExp import TopExp
    from OCP.TopoDS import TopoDS

    if fillet:
        return BRepFill.Face_s(a, b)
    wire = BRepBuilderAPI_MakeWire()
    wire.Add(a)
    wire.Add(BRepBuilderAPI_MakeEdge(TopExp.LastVertex_s(a, True), TopExp.LastVertex_s(b, True)).Edge())
    wire.Add(TopoDS.Edge(b.Reversed()))
    wire.Add(BRepBuilderAPI_MakeEdge(TopExp.FirstVertex_s(b, True), TopExp.FirstVertex_s(a, True)).Edge())
    return BRepBuilderAPI_MakeFace(wire.Wire(), True).Face()


def _band(surf, u_seam: float, za: float, zb: float, below: list[float], above: list[float]):
    """The outer wire of a band of the cylinder ``surf`` (its parameter u from the world angle
    u_seam) from za to zb: its bottom circle split at the world angles ``below`` (the seams of the
    band below), its top at ``above``, the seam edge at u = 0 and 2π; every edge with its curve in
    (u, z), counter-clockwise there."""
    from OCP.BRep import BRep_Builder
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge, BRepBuilderAPI_MakeVertex
    from OCP.Geom import Geom_Circle, Geom_Line
    from OCP.Geom2d import Geom2d_Line
    from OCP.gp import gp_Ax2, gp_Dir, gp_Dir2d, gp_Pnt, gp_Pnt2d
    from OCP.TopLoc import TopLoc_Location
    from OCP.TopoDS import TopoDS_Wire

    b, loc, R = BRep_Builder(), TopLoc_Location(), surf.Radius()
    x = gp_Dir(math.cos(u_seam), math.sin(u_seam), 0)

    def point(u, z):
        return gp_Pnt(R * math.cos(u_seam + u), R * math.sin(u_seam + u), z)

    def circle(z, angles):
        us = sorted({(a - u_seam) % (2 * math.pi) for a in angles} - {0.0})
        us = [0.0] + [u for u in us if 1e-9 < u < 2 * math.pi - 1e-9] + [2 * math.pi]
        verts = [BRepBuilderAPI_MakeVertex(point(u, z)).Vertex() for u in us[:-1]]
        verts.append(verts[0])
        curve, pc = Geom_Circle(gp_Ax2(gp_Pnt(0, 0, z), gp_Dir(0, 0, 1), x), R), Geom2d_Line(gp_Pnt2d(0, z), gp_Dir2d(1, 0))
        edges = []
        for k in range(len(us) - 1):
            e = BRepBuilderAPI_MakeEdge(curve, verts[k], verts[k + 1], us[k], us[k + 1]).Edge()
            b.UpdateEdge(e, pc, surf, loc, _TOL)
            edges.append(e)
        return edges, verts[0]

    low, v_low = circle(za, below)
    high, v_high = circle(zb, above)
    seam = BRepBuilderAPI_MakeEdge(Geom_Line(point(0.0, za), gp_Dir(0, 0, 1)), v_low, v_high, 0.0, zb - za).Edge()
    b.UpdateEdge(seam, Geom2d_Line(gp_Pnt2d(2 * math.pi, za), gp_Dir2d(0, 1)),
                 Geom2d_Line(gp_Pnt2d(0.0, za), gp_Dir2d(0, 1)), surf, loc, _TOL)
    wire = TopoDS_Wire()
    b.MakeWire(wire)
    for e in low:
        b.Add(wire, e)
    b.Add(wire, seam)
    for e in reversed(high):
        b.Add(wire, e.Reversed())
    b.Add(wire, seam.Reversed())
    wire.Closed(True)
    return surf, wire


def _free_angle(intervals: list[tuple[float, float]], default: float) -> float:
    """An angle (rad) inside the widest gap between the angular ``intervals`` (mod 2π)."""
    if not intervals:
        return default
    iv = sorted(((a % (2 * math.pi)), (a % (2 * math.pi)) + (b - a)) for a, b in intervals)
    best, angle = -1.0, default
    for k, (a, b) in enumerate(iv):
        nxt = iv[(k + 1) % len(iv)][0] + (2 * math.pi if k + 1 == len(iv) else 0.0)
        if nxt - b > best:
            best, angle = nxt - b, 0.5 * (b + nxt)
    return angle


def _laser_tube(design: Design, which: str):
    """A laser-cut circular tube built face by face, no boolean: the wall is cut into axial bands
    (split midway between cuts) whose cylinder faces carry the cuts' outlines as holes — each
    band's parametric seam turned into the widest gap between its cuts — joined by the cuts'
    walls and the end annuli, sewn into one closed shell."""
    from OCP.BRepBuilderAPI import (BRepBuilderAPI_MakeFace, BRepBuilderAPI_MakeSolid, BRepBuilderAPI_MakeWire,
                                    BRepBuilderAPI_Sewing)
    from OCP.BRepLib import BRepLib
    from OCP.TopAbs import TopAbs_FACE, TopAbs_FORWARD, TopAbs_SHELL
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    from cppr_fab.fabrication.laser.job import laser_job

    job = laser_job(design, which)
    ro = job.section.od / 2
    ri = ro - job.section.wall
    seam = math.radians(job.settings.seam_angle_deg)
    shift = 0.0 if which == "outer" else design.inner_extension
    z0, z1 = tube_span(design, which)
    cuts = []  # (u0, u1, v0, v1, r, ru): angles from +x, z in the design frame
    for c in job.notches:
        x0, x1, y0, y1, r = c.outline
        cuts.append((seam + y0 / ro, seam + y1 / ro, x0 - shift, x1 - shift, r, r / ro))
    # bands: cuts whose z ranges overlap share one; boundaries midway between neighbours
    cuts.sort(key=lambda c: c[2])
    groups: list[list] = []
    for c in cuts:
        if groups and c[2] < max(g[3] for g in groups[-1]):
            groups[-1].append(c)
        else:
            groups.append([c])
    edges_z = [z0] + [0.5 * (max(g[3] for g in a) + min(g[2] for g in b)) for a, b in zip(groups, groups[1:])] + [z1]
    if not groups:
        groups = [[]]
    # sewing, no analysis of degenerated shapes (a tube has none: a third of the sewing's time),
    # no cutting of edges (every edge has its exact twin: the bands' circles are split at both
    # neighbours' seams; cutting took 3/4 of the sewing's time), manifold
    sew = BRepBuilderAPI_Sewing(_TOL * 100, True, False, False, False)
    seams = [_free_angle([(c[0], c[1]) for c in band], seam) for band in groups]
    for k, (band, za, zb) in enumerate(zip(groups, edges_z, edges_z[1:])):
        u_seam = seams[k]
        below = [seams[k - 1]] if k > 0 else []
        above = [seams[k + 1]] if k + 1 < len(seams) else []
        outlines = {}
        for radius in (ro, ri):
            surf = _cyl(radius, u_seam)
            face = BRepBuilderAPI_MakeFace(*_band(surf, u_seam, za, zb, below, above), True)
            outlines[radius] = []
            for u0, u1, v0, v1, r, ru in band:
                d = (u0 - u_seam) % (2 * math.pi) + u_seam - u0  # the cut's angles inside this band's (seam, seam + 2π)
                edges = _outline_edges(surf, u_seam, u0 + d, u1 + d, v0, v1, r, ru)
                outlines[radius].append(edges)
                wire = BRepBuilderAPI_MakeWire()
                for e in edges:
                    if e is not None:
                        wire.Add(e)
                face.Add(TopoDS.Wire(wire.Wire().Reversed()))
            sew.Add(face.Face())
        # each cut's walls share the holes' own edges: the sewing has only the bands and ends to join
        for outer, inner in zip(outlines[ro], outlines[ri]):
            for k, (a, b) in enumerate(zip(outer, inner)):
                if a is not None:
                    sew.Add(_wall(a, b, fillet=bool(k % 2)))
    ends = [annulus(ro, ri, z, u) for z, u in ((z0, seams[0]), (z1, seams[-1]))]  # circles from the band's seam
    for face in ends:
        sew.Add(face)
    sew.Perform()
    shells = TopExp_Explorer(sew.SewedShape(), TopAbs_SHELL)
    shell = TopoDS.Shell(shells.Current())
    # the sewing orients the faces alike; the material is inside when the z0 end (made facing +z)
    # faces −z in the shell (a classification of a point, BRepLib.OrientClosedSolid, took 0.7 s)
    first = sew.Modified(ends[0])
    faces = TopExp_Explorer(shell, TopAbs_FACE)
    while faces.More() and not faces.Current().IsSame(first):
        faces.Next()
    if not faces.More():  # not expected: classify
        solid = BRepBuilderAPI_MakeSolid(shell).Solid()
        BRepLib.OrientClosedSolid_s(solid)
        return solid
    if faces.Current().Orientation() == TopAbs_FORWARD:
        shell = TopoDS.Shell(shell.Reversed())
    return BRepBuilderAPI_MakeSolid(shell).Solid()



def tube_shape(design: Design, which: str):
    """The tube ``which`` ("outer"/"inner") as one exact OpenCASCADE solid, design frame, mm."""
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Fuse

    if tube_model(design, which) != "laser":
        return print_tube(design, which)
    # built face by face, already minimal; merging its bands' cylinder faces would make one
    # face whose holes run past its parametric seam
    shape = _laser_tube(design, which)
    if which == "outer":
        shape = boolean(BRepAlgoAPI_Fuse(), shape, [r for _, _, r in ridge_solids(design)])
    return shape


# --------------------------------------------------------------------------- STEP files


class _QuietOCC:
    """OpenCASCADE's messenger prints transfer statistics on standard output (the CLI's): raise its
    printers' trace level to failures only while a file is written, then restore it."""

    def __enter__(self):
        from OCP.Message import Message, Message_Gravity

        self.printers = list(Message.DefaultMessenger_s().Printers())
        self.levels = [p.GetTraceLevel() for p in self.printers]
        for p in self.printers:
            p.SetTraceLevel(Message_Gravity.Message_Fail)
        return self

    def __exit__(self, *exc):
        for p, level in zip(self.printers, self.levels):
            p.SetTraceLevel(level)
        return False


def _step_bytes(parts: list[tuple[str, object]], title: str) -> bytes:
    """AP214 STEP of named solids (one product each), header fixed for byte-identical output."""
    with _QuietOCC():
        return _write_step(parts, title)


def _write_step(parts: list[tuple[str, object]], title: str) -> bytes:
    import os
    import tempfile

    from OCP.APIHeaderSection import APIHeaderSection_MakeHeader
    from OCP.IFSelect import IFSelect_RetDone
    from OCP.Interface import Interface_Static
    from OCP.STEPCAFControl import STEPCAFControl_Writer
    from OCP.STEPControl import STEPControl_AsIs
    from OCP.TCollection import TCollection_ExtendedString, TCollection_HAsciiString
    from OCP.TDataStd import TDataStd_Name
    from OCP.TDocStd import TDocStd_Document
    from OCP.XCAFDoc import XCAFDoc_DocumentTool

    doc = TDocStd_Document(TCollection_ExtendedString("cppr-fab"))
    tool = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    for name, shape in parts:
        label = tool.AddShape(shape, False)
        TDataStd_Name.Set_s(label, TCollection_ExtendedString(name))
    # the first writer of a process sets the STEP options to their defaults: make it before setting them
    writer = STEPCAFControl_Writer()
    Interface_Static.SetCVal_s("write.step.schema", "AP214IS")
    Interface_Static.SetCVal_s("write.step.unit", "MM")
    # edges as 3D curves only, without their curves in each face's (u, v) parameters: half the file
    # and half the writing time; a reader computes those from the exact surfaces (gmsh's OCC import
    # reads the same volumes and face types, tests/test_step.py)
    Interface_Static.SetIVal_s("write.surfacecurve.mode", 0)
    writer.SetNameMode(True)
    if not writer.Transfer(doc, STEPControl_AsIs):
        raise RuntimeError("OpenCASCADE could not transfer the solids to STEP")
    header = APIHeaderSection_MakeHeader(writer.ChangeWriter().Model())
    header.SetName(TCollection_HAsciiString(title))
    header.SetTimeStamp(TCollection_HAsciiString(STEP_EPOCH))
    header.SetAuthorValue(1, TCollection_HAsciiString("cppr-fab"))
    header.SetOrganizationValue(1, TCollection_HAsciiString(""))
    header.SetOriginatingSystem(TCollection_HAsciiString("cppr-fab"))
    header.SetAuthorisation(TCollection_HAsciiString(""))
    # OpenCASCADE writes only to a path; the caller's staging folder gets the bytes
    fd, path = tempfile.mkstemp(suffix=".step")
    os.close(fd)
    try:
        if writer.Write(path) != IFSelect_RetDone:
            raise RuntimeError("OpenCASCADE could not write the STEP file")
        with open(path, "rb") as f:
            return f.read()
    finally:
        os.unlink(path)


def tube_step_bytes(design: Design, which: str, shape=None) -> bytes:
    """``<which>.step``: one named solid (``<design>_<which>``), design frame, mm."""
    shape = tube_shape(design, which) if shape is None else shape
    return _step_bytes([(f"{design.name}_{which}", shape)], f"{design.name} {which} tube")


def assembly_step_bytes(design: Design, shapes: dict) -> bytes:
    """``assembly.step``: both tubes as named solids in place (tips flush), design frame, mm."""
    return _step_bytes([(f"{design.name}_{w}", shapes[w]) for w in ("outer", "inner")], f"{design.name} assembly")

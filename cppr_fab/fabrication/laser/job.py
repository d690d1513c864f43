"""Laser jobs on the unwrapped tube surface: notch contours, beam paths and marks (pure geometry).

No file formats here: :mod:`cppr_fab.fabrication.laser.dxf` and :mod:`cppr_fab.fabrication.laser.gcode` turn a
:class:`LaserJob` into bytes/text.

Unwrapped frame (fabrication.md, binding):

* X, mm: axial position from the proximal end of *that* tube (outer: X = z; inner:
  X = z + inner_extension).
* Y, mm: length along the tube's outer perimeter from the seam, counter-clockwise seen from the
  tip (ψ from +x toward +y): Y = r1 · ((ψ − seam) mod 2π) for a circle (unwrap radius r1 = OD/2,
  circumference π·OD); square and hexagon tubes unwrap along their perimeter.
* Y is periodic with the circumference P. A notch is stored in *continuous* Y: its centre lies in
  [0, P) and its contour may run past Y = 0 or Y = P when it crosses the seam (it is one
  contour; the rotary program cuts it with continuous rotation).

A notch is a rounded rectangle on that surface: axial extent h, circumferential extent the removed
arc length, centred opposite its backbone, all four corners filleted with the fillet radius.
Contours (:mod:`.contours`) are closed polylines of (x, y, bulge) vertices, counter-clockwise in the
(X, Y) plane; the settings and their checks are in :mod:`.settings`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from cppr_fab.fabrication.laser.contours import SEAM_EPS_MM, Vertex, clip_y, flatten, rounded_rect, y_of_angle
from cppr_fab.fabrication.laser.settings import TUBES, LaserSettings, laser_problems, laser_settings, removed_arcs
from cppr_fab.model.errors import DesignError
from cppr_fab.model.transmission import cut_width
from cppr_fab.model.values import Design, TubeSection

# LaserSettings, clip_y and flatten are re-exported for the DXF and G-code writers, which take a job
__all__ = ["BeamPath", "LaserJob", "LaserSettings", "Mark", "NotchCut", "beam_path", "clip_y", "flatten", "laser_job",
           "laser_sheet"]

# --------------------------------------------------------------------------- job values


@dataclass(frozen=True, slots=True)
class NotchCut:
    """One notch on the unwrapped surface of one tube.

    index: position in ``notches.rows`` (0-based; the paper's notch number is index + 1).
    x_start, length: the notch's axial start and length h on this tube, mm (design values).
    g: the notch table's cut size (flat depth or radial arc), mm; arc_removed: the outer-perimeter
    length removed, mm (= g for radial cuts, sections.flat_cut_arc_length for flat cuts).
    centre_angle_deg: ψ of the cut's centre (opposite the backbone), degrees in [0, 360).
    y_centre: Y of that centre, mm in [0, P). outline: the as-cut outline (the notch shrunk by
    the electropolish allowance) as (x0, x1, y0, y1, r) in continuous Y; contour: the same as a
    closed bulge polyline. crosses_seam: the outline runs past Y = 0 or Y = P.
    """

    index: int
    x_start: float
    length: float
    g: float
    arc_removed: float
    centre_angle_deg: float
    y_centre: float
    outline: tuple[float, float, float, float, float]
    contour: tuple[Vertex, ...]
    crosses_seam: bool
    kind: str = "notch"  # "transmission": one of a robot segment's symmetric pair of cuts (no notch row)

    @property
    def label(self) -> str:
        """How the laser files name it: ``notch 3 [rows[2]]`` or ``transmission cut 14``."""
        if self.kind == "transmission":
            return f"transmission cut {self.index + 1}"
        return f"notch {self.index + 1} [rows[{self.index}]]"

    @property
    def area(self) -> float:
        """Area of the as-cut outline, mm² (rectangle minus (4 − π) r² for the fillets)."""
        x0, x1, y0, y1, r = self.outline
        return (x1 - x0) * (y1 - y0) - (4 - math.pi) * r * r


@dataclass(frozen=True, slots=True)
class Mark:
    """A low-power centreline mark: an axial line at angle ψ = ±90° (the plane x = 0).

    label: what it marks ("notch 3 base", "tip"); x_start < x_end, mm; y, mm; angle_deg: ψ.
    The mark's distal end sits ``mark_gap_mm`` before the point it marks, in uncut material.
    """

    label: str
    x_start: float
    x_end: float
    y: float
    angle_deg: float


@dataclass(frozen=True, slots=True)
class BeamPath:
    """The beam-centre path of one notch: pierce point, lead-in, the contour offset inward by
    half the kerf (fillets flattened to the chord tolerance), then the closing overlap.

    points: (N, 2) float, mm, in continuous Y; points[0] is the pierce point; the contour loop
    starts and ends at points[loop_start] = points[loop_end].
    """

    index: int
    points: np.ndarray
    loop_start: int
    loop_end: int

    @property
    def length(self) -> float:
        """Beam travel with the laser on (lead-in + contour + overlap), mm."""
        return float(np.sum(np.hypot(*np.diff(self.points, axis=0).T)))


@dataclass(frozen=True, slots=True)
class LaserJob:
    """Everything a laser file of one tube needs, in the unwrapped frame (mm).

    circumference: P, the unwrap length; unwrap_radius: OD/2 for a circle (None for polygons,
    which unwrap along the perimeter); length: the tube's length (the part's X extent).
    """

    design_name: str
    tube: str
    section: TubeSection
    cut: str
    circumference: float
    unwrap_radius: float | None
    length: float
    settings: LaserSettings
    notches: tuple[NotchCut, ...]
    marks: tuple[Mark, ...]

    def beam_paths(self) -> tuple[BeamPath, ...]:
        """Beam paths of every notch, base to tip."""
        return tuple(beam_path(n, self.settings) for n in self.notches)


def beam_path(notch: NotchCut, s: LaserSettings) -> BeamPath:
    """Pierce inside the notch, lead in along +X to the middle of the proximal edge, cut the
    kerf-compensated contour counter-clockwise, overlap ``overlap_mm`` past the start."""
    k = 0.5 * s.kerf_mm
    x0, x1, y0, y1, r = notch.outline
    loop = flatten(rounded_rect(x0 + k, x1 - k, y0 + k, y1 - k, max(r - k, 0.0)), s.chord_tol_mm)
    start = loop[0]
    pts = []
    if s.lead_in_mm > 0:
        pts.append((start[0] + s.lead_in_mm, start[1]))
    loop_start = len(pts)
    pts.extend(map(tuple, loop))
    loop_end = len(pts) - 1
    left = s.overlap_mm
    i = 1
    while left > 1e-15:
        a, b = loop[i - 1], loop[i]
        seg = math.dist(a, b)
        if seg >= left:
            t = left / seg
            pts.append((a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])))
            break
        pts.append((b[0], b[1]))
        left -= seg
        i += 1
    arr = np.asarray(pts, dtype=float)
    arr.setflags(write=False)
    return BeamPath(index=notch.index, points=arr, loop_start=loop_start, loop_end=loop_end)


def _check(design: Design, tube: str) -> None:
    if tube not in TUBES:
        raise ValueError(f"tube must be 'outer' or 'inner', got {tube!r}")
    problems = laser_problems(design)
    if problems:
        raise DesignError(problems)


def laser_job(design: Design, tube: str) -> LaserJob:
    """The laser job of one tube ("outer" or "inner") of ``design``.

    Raises :class:`DesignError` listing :func:`laser_problems` when the settings do not fit.
    """
    _check(design, tube)
    s = laser_settings(design)
    t = design.outer if tube == "outer" else design.inner
    section = t.section
    P = section.circumference
    shift = 0.0 if tube == "outer" else design.inner_extension
    length = design.outer_length + shift
    e, r = s.electropolish_mm, s.fillet_radius_mm
    notches = []
    for j, (row, z, arc) in enumerate(zip(design.notches.rows, design.notches.z_bases(design.base_length),
                                          removed_arcs(design, tube))):
        if arc == 0:  # g_inner = 0: nothing to cut on this tube here
            continue
        phi = row.phi_outer if tube == "outer" else row.phi_inner
        psi_c = (phi + math.pi) % (2 * math.pi)
        yc = y_of_angle(section, psi_c, s.seam_angle_deg)
        x0 = z + shift
        outline = (x0 + e, x0 + row.h - e, yc - arc / 2 + e, yc + arc / 2 - e, r - e)
        crosses = outline[2] < -SEAM_EPS_MM or outline[3] > P + SEAM_EPS_MM
        notches.append(NotchCut(
            index=j, x_start=x0, length=row.h, g=row.g_outer if tube == "outer" else row.g_inner,
            arc_removed=arc, centre_angle_deg=math.degrees(psi_c) % 360.0, y_centre=yc, outline=outline,
            contour=rounded_rect(*outline), crosses_seam=crosses))
    marks = []
    n_rows = len(notches)  # the rows cut on this tube (an inner row with g_inner = 0 has none)
    notches += _transmission_cuts(design, tube, s, design.notches.n)
    if s.mark_tubes == "both" or s.mark_tubes == tube:
        ends = [(f"notch {n.index + 1} base", n.x_start) for n in notches[:n_rows]] + [("tip", length)]
        for label, x_end in ends:
            for ang in (90.0, 270.0):
                y = y_of_angle(section, math.radians(ang), s.seam_angle_deg)
                xe = x_end - s.mark_gap_mm
                marks.append(Mark(label=label, x_start=xe - s.mark_length_mm, x_end=xe, y=y, angle_deg=ang))
    return LaserJob(
        design_name=design.name, tube=tube, section=section, cut=design.cut, circumference=P,
        unwrap_radius=section.od / 2 if section.shape == "circle" else None, length=length, settings=s,
        notches=tuple(notches), marks=tuple(marks))


def _transmission_cuts(design: Design, tube: str, s: LaserSettings, first: int) -> list[NotchCut]:
    """The symmetric transmission notches of a robot segment (``design.extras["transmission"]``, a
    :class:`cppr_fab.model.transmission.Pattern`): two equal cuts per notch at ψ = a_j and a_j + π,
    indexed after the notch rows (``first`` …) and marked ``kind="transmission"``. The pattern's z is
    in the design frame; X = z + inner_extension on the inner tube, as for the notch rows."""
    pat = design.extras.get("transmission")
    if pat is None:
        return []
    t = design.outer if tube == "outer" else design.inner
    section, P = t.section, t.section.circumference
    g = pat.g_outer if tube == "outer" else pat.g_inner
    if g == 0:  # this tube is not cut through the transmission (design_cut's "uncut")
        return []
    arc = cut_width(section, design.cut, g, 0.0)  # a circle's cut is as wide at every angle
    e, r = s.electropolish_mm, s.fillet_radius_mm
    shift = 0.0 if tube == "outer" else design.inner_extension  # X is from this tube's proximal end
    out = []
    for z, a in zip(pat.z_bases(), pat.angles()):
        x0 = float(z) + shift
        for psi_c in (a, a + math.pi):
            yc = y_of_angle(section, psi_c % (2 * math.pi), s.seam_angle_deg)
            outline = (x0 + e, x0 + pat.h - e, yc - arc / 2 + e, yc + arc / 2 - e, r - e)
            out.append(NotchCut(
                index=first + len(out), x_start=x0, length=pat.h, g=float(g), arc_removed=arc,
                centre_angle_deg=math.degrees(psi_c) % 360.0, y_centre=yc, outline=outline,
                contour=rounded_rect(*outline), crosses_seam=outline[2] < -SEAM_EPS_MM or outline[3] > P + SEAM_EPS_MM,
                kind="transmission"))
    return out


def laser_sheet(design: Design, jobs: dict[str, LaserJob] | None = None,
                paths: dict[str, tuple[BeamPath, ...]] | None = None) -> dict[str, Any]:
    """JSON-able summary for ``report.json["laser"]``: the machine settings used, and per tube the
    unwrap, every notch (index 1-based, x_start, length, g, arc_removed, centre_angle_deg, y_centre,
    crosses_seam, as-cut outline) and mark, and the laser-on length, pierce count and an
    estimate of the beam-on time (cutting and marking feeds plus pierce dwells; rapids excluded).

    ``jobs`` and ``paths``: each tube's :func:`laser_job` of ``design`` and its
    :meth:`LaserJob.beam_paths`, when the caller has made them already (the build, for its files).

    Raises :class:`DesignError` listing :func:`laser_problems` when the settings do not fit.
    """
    _check(design, "outer")
    s = laser_settings(design)
    tubes = {}
    for tube in TUBES:
        job = laser_job(design, tube) if jobs is None else jobs[tube]
        beams = job.beam_paths() if paths is None else paths[tube]
        cut_len = sum(p.length for p in beams)
        mark_len = sum(m.x_end - m.x_start for m in job.marks)
        tubes[tube] = {
            "shape": job.section.shape,
            "od_mm": job.section.od,
            "wall_mm": job.section.wall,
            "length_mm": job.length,
            "circumference_mm": job.circumference,
            "unwrap_radius_mm": job.unwrap_radius,
            "a_deg_per_mm": 360.0 / job.circumference,
            "notches": [{
                "index": n.index + 1,  # 1-based, as everywhere in report.json
                "x_start": n.x_start,
                "length": n.length,
                "g": n.g,
                "arc_removed": n.arc_removed,
                "centre_angle_deg": n.centre_angle_deg,
                "y_centre": n.y_centre,
                "crosses_seam": n.crosses_seam,
                "cut_outline": {"x0": n.outline[0], "x1": n.outline[1], "y0": n.outline[2],
                                "y1": n.outline[3], "fillet_radius": n.outline[4]},
            } for n in job.notches],
            "marks": [{"label": m.label, "x_start": m.x_start, "x_end": m.x_end, "y": m.y,
                       "angle_deg": m.angle_deg} for m in job.marks],
            "cut_length_mm": cut_len,
            "mark_length_mm": mark_len,
            "pierces": len(beams),
            "beam_on_time_s": 60.0 * cut_len / s.feed_mm_min + 60.0 * mark_len / s.mark_feed_mm_min
            + len(beams) * s.pierce_s,
        }
    return {
        "units": "mm",
        "cut": design.cut,
        "g_meaning": "removed arc length on the outer perimeter" if design.cut == "radial"
        else "flat-cut depth from the tube's own outer surface (arc_removed: where that cut meets the outer surface)",
        "frame": "X axial from each tube's proximal end; Y perimeter length from the seam, "
                 "counter-clockwise from +x toward +y; A = 360 * Y / circumference degrees",
        "settings": s.as_dict(),
        "tubes": tubes,
    }

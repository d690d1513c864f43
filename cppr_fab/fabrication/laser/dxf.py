"""DXF flat patterns of a tube's laser job (ezdxf), as bytes.

Layers (by convention, written in the file's note as well):

* ``CUT`` — closed notch outlines, through cuts. R2010: LWPOLYLINE with bulge arcs for the
  fillets; R12: plain closed POLYLINE, fillets flattened to ``chord_tol_mm``. Kerf is NOT applied:
  the outline is the material to remove (the CAM offsets the beam half a kerf inward).
* ``MARK`` — low-power centreline marks (LINE).
* ``OUTLINE`` — the unwrapped tube boundary [0, L] × [0, P] (not cut).
* ``NOTE`` — the text note: units, unwrap, seam, seam handling, layers, design name (not cut), as
  TEXT lines above the strip, wrapped to stay within the part's length (:func:`note_layout`).

Seam handling follows ``fabrication.laser.dxf_seam``: ``split`` (default) clips a notch that
crosses the seam into closed pieces that meet along Y = 0 / Y = P, so every CUT contour lies inside
the OUTLINE strip and CAM that knows nothing of the wrap cuts it right; ``extend`` keeps it as one
closed contour whose Y runs past 0 or P, for wrap-aware CAM (which wraps Y modulo P).

The file is deterministic: ezdxf's fixed-metadata switch is set for the write (and restored).
"""

from __future__ import annotations

import io
import textwrap

import ezdxf
from ezdxf import units
from ezdxf.document import Drawing

from cppr_fab.model.values import Design
from cppr_fab.fabrication.laser.job import LaserJob, clip_y, flatten, laser_job

LAYERS = {"CUT": 1, "MARK": 5, "OUTLINE": 8, "NOTE": 7}  # name: ACI colour (red, blue, grey, white)
#: Text height of the note, mm: readable next to a ~10 mm wide strip, small enough to stay clear.
TEXT_HEIGHT_MM = 0.4
#: The widest a note character may be, in text heights: no glyph of the usual CAD fonts (LibreCAD's
#: standard, DejaVu, Arial; ezdxf measures DejaVu Sans Condensed at 0.6-0.7 on these lines) is wider
#: than its height with its spacing, so a line of n characters is at most n × height long.
CHAR_WIDTH = 1.0
#: Fewest characters per note line: a part too short for this many at TEXT_HEIGHT_MM gets smaller text.
MIN_CHARS = 40


def dxf_bytes(design: Design, tube: str, *, r12: bool = False) -> bytes:
    """The flat-pattern DXF of one tube ("outer" | "inner"); R2010 by default, R12 with ``r12``.

    Raises :class:`~cppr_fab.model.errors.DesignError` when :func:`laser_problems` finds problems.
    """
    return job_dxf_bytes(laser_job(design, tube), r12=r12)


def cut_pieces(job: LaserJob) -> list[tuple[int, tuple]]:
    """(notch index, closed bulge contour) for every CUT contour of the flat pattern, following
    the job's ``dxf_seam`` setting."""
    P = job.circumference
    out = []
    for n in job.notches:
        if not n.crosses_seam or job.settings.dxf_seam == "extend":
            out.append((n.index, n.contour))
            continue
        for k in (-1, 0, 1):  # the strip copies the contour overlaps: [kP, (k + 1)P]
            piece = clip_y(clip_y(n.contour, k * P, "above"), (k + 1) * P, "below")
            if piece:
                out.append((n.index, tuple((x, y - k * P, b) for x, y, b in piece)))
    return out


def _note(job: LaserJob, r12: bool) -> list[str]:
    s = job.settings
    sec = job.section
    P = job.circumference
    n_cross = sum(n.crosses_seam for n in job.notches)
    if sec.shape == "circle":
        unwrap = (f"UNWRAP: outer surface, diameter {sec.od:.4f} mm (unwrap radius {sec.od / 2:.4f} mm), "
                  f"circumference pi*OD = {P:.4f} mm")
    else:
        size = "side" if sec.shape == "square" else f"across {sec.hexagon_od}"
        unwrap = (f"UNWRAP: along the outer perimeter of the {sec.shape} (od {sec.od:.4f} mm {size}, flats "
                  f"facing +-x), perimeter {P:.4f} mm")
    if s.dxf_seam == "extend":
        seam = (f"SEAM HANDLING: extend - a notch crossing the seam is ONE closed CUT contour whose Y runs "
                f"past 0 or {P:.4f}; needs wrap-aware CAM: wrap Y modulo {P:.4f} ({n_cross} of "
                f"{len(job.notches)} notches cross)")
    else:
        seam = (f"SEAM HANDLING: split - a notch crossing the seam is split at Y = 0 / Y = {P:.4f} into "
                f"closed CUT pieces that meet along the seam ({n_cross} of {len(job.notches)} notches cross)")
    units_line = ("UNITS: millimetres, 1 drawing unit = 1 mm, scale 1:1"
                  + (" (R12 has no $INSUNITS header)" if r12 else " ($INSUNITS = 4)"))
    cut = ("notch table: flat-cut depths g, converted to the removed outer arc" if job.cut == "flat"
           else "notch table: radial cuts, g = removed outer arc")
    fmt = (f"R12: plain closed POLYLINEs, fillets flattened to {s.chord_tol_mm:g} mm chord error" if r12
           else "R2010: closed LWPOLYLINEs, fillets as bulge arcs")
    return [
        f"cppr-fab laser flat pattern - design {job.design_name}, {job.tube} tube, length {job.length:.4f} mm",
        units_line,
        unwrap,
        "X: axial position from this tube's proximal end; Y: length along the outer surface from the seam, "
        "counter-clockwise seen from the tip (psi from +x toward +y)",
        f"SEAM: psi = {s.seam_angle_deg:g} deg at Y = 0 and Y = {P:.4f}; rotary A = 360 * Y / {P:.4f} deg",
        seam,
        "LAYERS: CUT = through cuts (notch outlines; kerf NOT applied, offset the beam "
        f"{s.kerf_mm / 2:g} mm inward), MARK = low-power centreline marks at psi = 90/270 deg, "
        "OUTLINE = unwrapped tube boundary (do not cut), NOTE = this text (do not cut)",
        f"fillet radius {s.fillet_radius_mm:g} mm on all notch corners; kerf {s.kerf_mm:g} mm; electropolish "
        f"allowance {s.electropolish_mm:g} mm (outlines already that much smaller on every edge)",
        f"{cut}; {fmt}",
    ]


def note_layout(job: LaserJob, r12: bool) -> tuple[float, list[str]]:
    """Text height (mm) and the note's lines, wrapped at word boundaries so that every line, at
    :data:`CHAR_WIDTH` × height per character, fits within the part's length (X from 0 to L):
    viewers such as LibreCAD zoom to the part and clip what runs past it. Continuation lines are
    indented by two spaces."""
    height = min(TEXT_HEIGHT_MM, job.length / (MIN_CHARS * CHAR_WIDTH))
    width = max(MIN_CHARS, int(job.length / (height * CHAR_WIDTH) + 1e-9))
    lines = [part for text in _note(job, r12)
             for part in textwrap.wrap(text, width, subsequent_indent="  ", break_on_hyphens=False)]
    return height, lines


def job_dxf_bytes(job: LaserJob, *, r12: bool = False) -> bytes:
    """DXF bytes of a :class:`LaserJob` (see the module docstring for the content)."""
    fixed = ezdxf.options.write_fixed_meta_data_for_testing
    try:
        ezdxf.options.write_fixed_meta_data_for_testing = True
        if r12:
            # R12 has no $INSUNITS; ezdxf.new(units=...) would only log that it drops it. The
            # note states the units instead.
            doc = Drawing.new("R12")
        else:
            doc = ezdxf.new("R2010", units=units.MM)
        for name, color in LAYERS.items():
            doc.layers.add(name, color=color)
        msp = doc.modelspace()
        tol = job.settings.chord_tol_mm
        y_top = job.circumference
        for _, contour in cut_pieces(job):
            y_top = max(y_top, *(v[1] for v in contour))
            if r12:
                pts = [tuple(p) for p in flatten(contour, tol)[:-1]]
                msp.add_polyline2d(pts, close=True, dxfattribs={"layer": "CUT"})
            else:
                msp.add_lwpolyline(contour, format="xyb", close=True, dxfattribs={"layer": "CUT"})
        box = [(0.0, 0.0), (job.length, 0.0), (job.length, job.circumference), (0.0, job.circumference)]
        if r12:
            msp.add_polyline2d(box, close=True, dxfattribs={"layer": "OUTLINE"})
        else:
            msp.add_lwpolyline(box, format="xy", close=True, dxfattribs={"layer": "OUTLINE"})
        for m in job.marks:
            msp.add_line((m.x_start, m.y), (m.x_end, m.y), dxfattribs={"layer": "MARK"})
        height, lines = note_layout(job, r12)
        for i, text in enumerate(lines):
            y = y_top + 1.0 + (len(lines) - 1 - i) * 1.75 * height
            msp.add_text(text, height=height, dxfattribs={"layer": "NOTE", "insert": (0.0, y)})
        # ezdxf adds its required CLASSES from a set at write time, so their order would follow
        # PYTHONHASHSEED: add them now, sorted, for byte-identical files across processes
        if not r12:
            doc.classes.add_required_classes(doc.dxfversion)
            doc.classes.classes = type(doc.classes.classes)(sorted(doc.classes.classes.items()))
        stream = io.StringIO()
        doc.write(stream)
        return doc.encode(stream.getvalue())
    finally:
        ezdxf.options.write_fixed_meta_data_for_testing = fixed

"""Rotary-laser G-code (RS-274, mm) of a tube's laser job, as text.

Axes: X is the axial position from the tube's proximal end, mm; the rotary word is A in degrees,
A = 360 · Y / P (P = π·OD for a circle, the perimeter for square/hexagon tubes, where A is the
perimeter-proportional angle, not the true rotation), or Y in surface mm when
``rotary_axis == "Y"``. Rotation is continuous: each contour starts at A in [−180°, 180°) and
keeps turning through the seam without a wrap (A then runs to about ±360°), so nothing rewinds
while the laser is on; the rotation back between contours is a rapid with the laser off.

Feed convention (``feed_mode``): ``inverse_time`` (default) runs every G1 in G93 with
F = 1 / (minutes for the block) = feed / (block length on the unwrapped surface), so the surface
speed is exactly the feed whatever mixes of X and A a block has; ``surface`` runs G94 with F the
surface speed in mm/min (exact when the rotary word is Y; with A the controller must be set up to
apply F to the unwrapped surface).

Laser and assist gas follow the controller dialect (:mod:`.dialects`: ``controller`` preset plus
overrides): ``<laser_on_code> <power_word><power>`` on, with the power written on the dialect's
``power_scale`` (percent, 0–1000 or 0–255); ``<laser_off_code>`` off; G4 P<seconds> pierce dwell;
``gas_on_code`` after the start block and ``gas_off_code`` before the end, when given. Rapids (G0)
and moves between contours always run with the laser off.

Comments are parenthesised and carry no ``(``, ``)``, ``;`` or ``%`` (many controllers and parsers
take ``%`` for the program delimiter and stop reading there). A program with ``rotary_axis: Y``
never names an A axis.

Each notch, base to tip: G0 to a pierce point inside the notch (scrap), laser on + G4 dwell (on a
laser-mode controller, GRBL: G1 without moving, M3 for the dwell, then the cut's M4; see
:func:`_pierce`), a straight
lead-in along +X to the middle of the notch's proximal edge, the contour offset inward by half the
kerf (fillets flattened to ``chord_tol_mm``), a closing overlap, laser off. Marks are cut first (intact
tube), at the mark power and feed, without a dwell. The program ends with the laser off and M30.
"""

from __future__ import annotations

import math
import textwrap

from cppr_fab.model.values import Design
from cppr_fab.fabrication.laser.dialects import LASER_MODE_CONTROLLERS, PIERCE_CODE, PRESETS, SCALES, power_value
from cppr_fab.fabrication.laser.job import BeamPath, LaserJob, LaserSettings, laser_job

#: Decimals of the X/Y/A words: 1e-4 mm (X, Y) and 1e-4° (≈ 3.5 nm of surface on a 4 mm tube),
#: far below machine resolution, so rounding never matters; the F word gets the same 4 decimals.
DECIMALS = 4


def gcode_text(design: Design, tube: str) -> str:
    """The rotary G-code of one tube ("outer" | "inner").

    Raises :class:`~cppr_fab.model.errors.DesignError` when :func:`laser_problems` finds problems.
    """
    return job_gcode_text(laser_job(design, tube))


def _f(v: float) -> str:
    s = f"{v:.{DECIMALS}f}"
    return "0." + "0" * DECIMALS if s == "-0." + "0" * DECIMALS else s


def _g(v: float) -> str:
    """Short form of a setting value for comments."""
    return f"{v:g}" if isinstance(v, float) else str(v)


#: Longest comment line, characters: short enough for controllers with an 80-character line
#: buffer (GRBL), long enough to keep each header fact on one or two lines.
COMMENT_WIDTH = 72


def _comment(text: str) -> list[str]:
    """Parenthesised comment lines: no nested parentheses, no ';' (an end-of-line comment in
    some dialects), no '%' (a program delimiter), wrapped at word boundaries to :data:`COMMENT_WIDTH`."""
    clean = text.replace("(", "[").replace(")", "]").replace(";", ",").replace("%", "percent")
    return [f"({part})" for part in textwrap.wrap(clean, COMMENT_WIDTH - 2, break_long_words=False)]


class _Writer:
    """Emits moves in rounded machine coordinates and keeps the rotary position continuous."""

    def __init__(self, job: LaserJob, lines: list[str]):
        s = job.settings
        self.inverse = s.feed_mode == "inverse_time"
        self.word = s.rotary_axis
        self.P = job.circumference
        self.lines = lines
        self.x: float | None = None  # last X word, mm
        self.y = 0.0  # surface position the last rotary word encodes, mm (continuous)
        self.feed_set: float | None = None

    def _rot(self, y: float) -> tuple[str, float]:
        """Rotary word text for surface position y, and the surface position it encodes."""
        if self.word == "A":
            a = float(_f(360.0 * y / self.P))
            return _f(a), a * self.P / 360.0
        yr = float(_f(y))
        return _f(yr), yr

    def shift_for(self, y: float) -> float:
        """Multiple of P that brings surface position y (a contour's or mark's start) into
        [−P/2, P/2), i.e. A into [−180°, 180°): A stays bounded however many contours follow.
        Inside a contour A then runs on continuously (past ±180°, never wrapped)."""
        return -self.P * math.floor(y / self.P + 0.5)

    def rapid(self, x: float, y: float) -> None:
        xs, (ws, yv) = _f(x), self._rot(y)
        self.lines.append(f"G0 X{xs} {self.word}{ws}")
        self.x, self.y = float(xs), yv

    def cut(self, x: float, y: float, feed: float) -> None:
        xs, (ws, yv) = _f(x), self._rot(y)
        xv = float(xs)
        length = math.hypot(xv - self.x, yv - self.y)
        if length == 0.0:
            return
        if self.inverse:
            fword = f" F{_f(feed / length)}"
        else:
            fword = "" if self.feed_set == feed else f" F{_f(feed)}"
            self.feed_set = feed
        self.lines.append(f"G1 X{xs} {self.word}{ws}{fword}")
        self.x, self.y = xv, yv

    def cuts(self, points: list[list[float]], dy: float, feed: float) -> None:
        """:meth:`cut` to every (x, y + dy) of ``points`` in turn: the same words, with the per-move
        work inlined (a robot's tube has thousands of moves)."""
        f, word, P, on_a, inverse = _f, self.word, self.P, self.word == "A", self.inverse
        append = self.lines.append
        x0, y0 = self.x, self.y
        for x, y in points:
            y = y + dy
            xs = f(x)
            if on_a:
                a = float(f(360.0 * y / P))
                ws, yv = f(a), a * P / 360.0
            else:
                yv = float(f(y))
                ws = f(yv)
            xv = float(xs)
            length = math.hypot(xv - x0, yv - y0)
            if length == 0.0:
                continue
            if inverse:
                fword = f" F{f(feed / length)}"
            else:
                fword = "" if self.feed_set == feed else f" F{f(feed)}"
                self.feed_set = feed
            append(f"G1 X{xs} {word}{ws}{fword}")
            x0, y0 = xv, yv
        self.x, self.y = x0, y0


def _power(s: LaserSettings, pct: float) -> str:
    """The laser-on block for ``pct`` % power in the job's dialect, e.g. ``M4 S800``."""
    return f"{s.laser_on_code} {s.power_word}{_g(power_value(pct, s.power_scale))}"


def _pierce(s: LaserSettings, w: "_Writer") -> list[str]:
    """The blocks that turn the beam on at a pierce point and dwell there.

    Most dialects: laser on, then G4. A laser-mode controller (GRBL 1.1 ``$32=1``; its
    doc/markdown/laser_mode.md) fires only in a G1/G2/G3 motion mode, and under M4 only while
    moving: after the rapid to the pierce point the program enters G1 without moving (GRBL accepts
    a G1 with no axis words; it needs a feed, the cut feed here, which in G93 moves nothing),
    pierces under M3 (constant power, on while standing) for the dwell, and then cuts under the
    dialect's laser-on code (M4, dynamic power)."""
    on = _power(s, s.power_pct)
    if s.controller not in LASER_MODE_CONTROLLERS or s.pierce_s <= 0:
        return [on] + ([f"G4 P{_g(s.pierce_s)}"] if s.pierce_s > 0 else [])
    if not w.inverse:
        w.feed_set = s.feed_mm_min
    out = [f"G1 F{_f(s.feed_mm_min)}", f"{PIERCE_CODE} {s.power_word}{_g(power_value(s.power_pct, s.power_scale))}",
           f"G4 P{_g(s.pierce_s)}"]
    return out + ([on] if s.laser_on_code != PIERCE_CODE else [])


def _header(job: LaserJob) -> list[str]:
    s = job.settings
    sec = job.section
    P = job.circumference
    k = s.kerf_mm / 2
    on_a = s.rotary_axis == "A"
    rot = (f"A: rotary, degrees, A = 360 * Y / {P:.4f}" if on_a
           else "Y: rotary as surface length, mm")
    feed = ("inverse time G93 - every G1 carries F = 1 / minutes for the block = feed / surface length of "
            "the block [X and surface Y], so the surface speed equals the feed" if s.feed_mode == "inverse_time"
            else "surface G94 - F is the surface speed in mm/min on the unwrapped surface")
    if sec.shape == "circle":
        size = f"circle OD {sec.od:.4f} mm, unwrap radius {sec.od / 2:.4f} mm, circumference pi*OD {P:.4f} mm"
    else:
        size = f"{sec.shape} od {sec.od:.4f} mm [flats facing +-x], unwrapped along the perimeter {P:.4f} mm"
    cut = ("flat-cut depths g converted to the removed outer arc" if job.cut == "flat"
           else "radial cuts, g = removed outer arc")
    seam = (f"seam: psi = {_g(s.seam_angle_deg)} deg at A = 0; every contour starts at A in [-180, 180) and "
            "rotates continuously through the seam [A may pass +-180 and run to about +-360], no rewind while "
            "the laser is on" if on_a else
            f"seam: psi = {_g(s.seam_angle_deg)} deg at Y = 0; every contour starts at Y in [-{P / 2:.4f}, "
            f"{P / 2:.4f}) and runs continuously through the seam [Y may pass +-{P / 2:.4f}], no rewind while "
            "the laser is on")
    scale = {"percent": "percent of full power, 0-100"}.get(s.power_scale, f"0-{SCALES[s.power_scale]:g} = full power")
    preset = PRESETS.get(s.controller, {})
    changed = [key for key, v in preset.items() if getattr(s, key) != v]
    dialect = f"controller dialect: {s.controller}" + (f", overriding {', '.join(changed)}" if changed else "")
    gas = (f"assist gas: {s.gas_on_code} on after the start block, {s.gas_off_code} off before the end"
           if s.gas_on_code else "assist gas: no codes [none given]")
    out = [
        "cppr-fab rotary laser program",
        f"design: {job.design_name}",
        f"tube: {job.tube}, {size}, wall {sec.wall:.4f} mm, length {job.length:.4f} mm",
        "units: mm G21, absolute G90, plane G17, no cutter compensation G40 - the beam path is already offset",
        f"X: axial mm from this tube's proximal end; {rot}; Y = surface length from the seam, "
        "counter-clockwise seen from the tip",
        seam,
        f"feed convention: {feed}",
        dialect,
        f"laser: {s.laser_on_code} {s.power_word}<power> on, {s.laser_off_code} off, {s.power_word} in {scale}; "
        "pierce dwell G4 P<seconds> [notches only: marks start without a dwell]",
        *([f"laser mode [GRBL 1.1 $32=1, doc/markdown/laser_mode.md]: the beam fires only in G1/G2/G3 motion "
           f"mode, and under M4 only while moving; so each pierce enters G1 without moving [G1 F{_g(s.feed_mm_min)}], "
           f"pierces under {PIERCE_CODE} constant power during the G4 dwell, then cuts under "
           f"{s.laser_on_code} {'dynamic' if s.laser_on_code == 'M4' else 'constant'} power; rapids G0 "
           "always run dark"] if s.controller in LASER_MODE_CONTROLLERS and s.pierce_s > 0 else []),
        gas,
        f"cut power {_g(s.power_pct)} % [{_power(s, s.power_pct)}], mark power {_g(s.mark_power_pct)} % "
        f"[{_power(s, s.mark_power_pct)}]",
        f"cut feed {_g(s.feed_mm_min)} mm/min, mark feed {_g(s.mark_feed_mm_min)} mm/min [surface speed]",
        f"pierce dwell {_g(s.pierce_s)} s inside each notch [scrap]; lead-in {_g(s.lead_in_mm)} mm; closing "
        f"overlap {_g(s.overlap_mm)} mm",
        f"kerf {_g(s.kerf_mm)} mm: beam path offset {k:g} mm inward; fillet radius {_g(s.fillet_radius_mm)} mm "
        f"[beam path {max(s.fillet_radius_mm - s.electropolish_mm - k, 0.0):g} mm]",
        f"chord tolerance {_g(s.chord_tol_mm)} mm: fillets flattened to G1 chords, no G2/G3",
        f"electropolish allowance {_g(s.electropolish_mm)} mm: each notch cut this much smaller on every edge",
        f"axial travel {_g(s.travel_mm)} mm",
        f"notch table: {cut}",
        f"order: {len(job.marks)} marks first [psi 90/270 deg], then {len(job.notches)} notches base to tip",
    ]
    for n in job.notches:
        out.append(f"{n.label}: X {n.x_start:.4f} h {n.length:.4f} arc "
                   f"{n.arc_removed:.4f} mm centred at psi {n.centre_angle_deg:.3f} deg"
                   + (", crosses the seam" if n.crosses_seam else ""))
    out += [f"setting {key} = {_g(v)}" for key, v in s.as_dict().items()]
    return out


def job_gcode_text(job: LaserJob, paths: tuple[BeamPath, ...] | None = None) -> str:
    """G-code text of a :class:`LaserJob` (see the module docstring for the conventions); ``paths``:
    its :meth:`~LaserJob.beam_paths` when the caller has them already."""
    s = job.settings
    lines = [c for t in _header(job) for c in _comment(t)]
    w = _Writer(job, lines)
    lines.append("G17 G21 G40 G90 " + ("G93" if w.inverse else "G94"))
    lines.append(s.laser_off_code)
    if s.gas_on_code:
        lines.append(s.gas_on_code)
    for m in job.marks:
        lines += _comment(f"mark: {m.label}, psi {m.angle_deg:g} deg")
        y = m.y + w.shift_for(m.y)
        w.rapid(m.x_start, y)
        lines.append(_power(s, s.mark_power_pct))
        w.cut(m.x_end, y, s.mark_feed_mm_min)
        lines.append(s.laser_off_code)
    for n, path in zip(job.notches, job.beam_paths() if paths is None else paths):
        pts = path.points
        lines += _comment(f"{n.label} ({n.index + 1} of {len(job.notches)} cuts)" if n.kind == "transmission"
                          else f"notch {n.index + 1} of {len(job.notches)} [rows[{n.index}]]")
        dy = w.shift_for(pts[0][1])
        w.rapid(pts[0][0], pts[0][1] + dy)
        lines += _pierce(s, w)
        w.cuts(pts[1:].tolist(), dy, s.feed_mm_min)
        lines.append(s.laser_off_code)
    if s.gas_off_code:
        lines.append(s.gas_off_code)
    if w.inverse:
        lines.append("G94")
    lines.append("M30")
    return "\n".join(lines) + "\n"

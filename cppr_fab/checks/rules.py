"""The rule table and the result value every check returns (shared by the rule-group modules).

Each rule has a stable code (grouped by hundreds: 1xx fit and clearance, 2xx buckling and axial
compression, 3xx strain, 4xx notch closure and self-contact, 5xx model validity, 6xx fabrication,
7xx across the segments of a robot, :mod:`.robot`)
and a stable dotted name; :data:`RULES` lists every code with the rule in words, in one place. A
result is a frozen :class:`Check`; :class:`CheckSettings` names the thresholds. Pure, no I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Sequence

import numpy as np

from cppr_fab.model import backbone

Status = Literal["pass", "warn", "fail"]
STATUSES: tuple[Status, ...] = ("fail", "warn", "pass")

#: code → (stable name, rule in words)
RULES: dict[str, tuple[str, str]] = {
    "C101": ("clearance.fit", "the inner tube's outline lies inside the outer bore (true minimum gap between the "
             "concentric outlines, tessellated at a fine chord, > 0)"),
    "C102": ("clearance.rotation", "square/hexagon: the inner tube cannot turn half a facet (±45° / ±30°, beyond "
             "which it spins freely) in the bore; warn when its free rotation exceeds a quarter facet"),
    "C103": ("clearance.window", "radial clearance inside the method's window (print 0.4–0.6 mm, laser ≥ 0.05 mm, "
             "or fabrication.clearance_mm); warn outside"),
    "C104": ("clearance.curvature_loss", "estimated curvature loss from clearance δ/(|d| + δ) (Sec. IV-C); warn above "
             "20 %"),
    "C201": ("buckling.outer", "pulling compresses the outer tube: h ≤ h_cr = π√(E·I_min/τ_max) per notch (fail); "
             "warn above the paper's printed √(π·E·I/τ)"),
    "C202": ("buckling.inner", "pushing compresses the inner tube: h ≤ h_cr = π√(E·I_min/|τ|_max) per notch (fail); "
             "warn above the paper's printed √(π·E·I/τ)"),
    "C203": ("compression.outer", "pulling: axial stress τ/A of the outer notch below the compressive limit (yield "
             "stress, else E·ε_max)"),
    "C204": ("compression.inner", "pushing: axial stress |τ|/A of the inner notch below the compressive limit"),
    "C301": ("strain.peak", "peak edge strain over the actuation range ≤ ε_FS (warn) and ≤ ε_max of its tube (fail)"),
    "C401": ("closure.outer", "the outer notch opening stays open: |κ_o| < 1/(γ̄_o + e_o) when bending toward its cut "
             "side (fail); warn above 90 %"),
    "C402": ("closure.inner", "the inner notch opening stays open: |κ_i| < 1/(γ̄_i + e_i) when bending toward its cut "
             "side (fail); warn above 90 %"),
    "C403": ("self_contact", "centreline curvature |κ| < 1/e_o (the paper's 2/OD for circles; e_o the outer half "
             "extent across the notch) over the range (Sec. III-C; fail); warn above "
             "90 %"),
    "C501": ("model.rigid_length", "c ≥ OD_o/2 so the uncut parts act rigid (Sec. II-A; warn)"),
    "C502": ("model.depth_outer", "outer notch depth ≥ 50 % of the tube's extent across the cut (Sec. II-A; warn)"),
    "C503": ("model.depth_inner", "inner notch depth ≥ 50 % of the tube's extent across the cut (Sec. II-A; warn), "
             "or 0: an uncut inner tube"),
    "C504": ("model.length_ratio", "l ≤ h < 2l when pulling (Sec. III-C; fail)"),
    "C505": ("model.spacing", "c ≤ h (β ≤ 0.5) keeps the beam model accurate (Secs. II-G, VI; warn)"),
    "C506": ("model.first_notch", "pushing needs n ≥ 2: notch 1 is held straight by the first-notch rule (fail); "
             "warn when pushing a printed pair with clearance above its window (Sec. VI)"),
    "C507": ("model.actuation_range", "q_min < q_max and the range is reachable (pull below Σh) (fail)"),
    "C508": ("model.fea_neutral_axis", "where the notch cells were solved by FEA (cppr-fab fea, build --fea): "
             "|γ_FEA − γ̄| ≤ 5 % of γ̄ in both tubes (Sec. II-G; warn)"),
    "C601": ("fab.backbone_outer", "outer backbone width (material left across the notch) ≥ the method's smallest "
             "feature (print 2 × nozzle, laser 4 × kerf) and ≥ the tube's min_backbone_mm when given"),
    "C602": ("fab.backbone_inner", "inner backbone width ≥ the method's smallest feature and the tube's "
             "min_backbone_mm when given"),
    "C603": ("fab.web", "web between notches c ≥ the method's smallest feature"),
    "C604": ("fab.wall", "print: both walls ≥ 2 × nozzle"),
    "C605": ("fab.build_volume", "print: both tubes in their print pose fit the stated bed side by side (plate.3mf: "
             "lengthwise, crosswise or diagonally); laser: each tube fits the axial travel"),
    "C606": ("fab.ridges", "print ridges: width and length ≥ nozzle, a wall under them, no longer than the rigid part "
             "each sits on"),
    "C607": ("fab.marks", "laser marks: length ≥ kerf and length + gap fit the uncut tube before each notch and the "
             "tip"),
    "C608": ("fab.fillet", "laser: notch-root fillet radius ≥ kerf/2 and ≤ h/2"),
    "C609": ("fab.laser_radial_walls", "laser with a flat-cut table: the pair the laser actually cuts (radial walls "
             "through the flat cuts' arcs) stays within ε_FS (warn) and ε_max (fail) over the range; the declared "
             "flat model is what the other checks judge"),
    "C610": ("fab.mesh_verified", "each tube mesh the build writes is watertight, one body, of positive volume, and "
             "its slices through every notch match the section model's area and centroid within the tessellation "
             "bound (build only)"),
    "C611": ("fab.laser_files_match_mesh", "laser: every cut each tube's DXF and G-code make is an opening of that "
             "tube's mesh at the same X and Y, as long and with the same removed arc within the tessellation bound, "
             "and every opening is cut (build only)"),
    "C701": ("robot.nested_fit", "segment k + 1's outer tube fits segment k's inner bore (gap > 0, fail) within the "
             "clearance window (warn)"),
    "C702": ("robot.lumen", "open lumen (innermost bore) ≥ lumen_min_mm when given (fail)"),
    "C703": ("robot.notch_overlap", "segment k + 1's first notch lies beyond segment k's tip: asymmetric notch regions "
             "do not overlap (Sec. V; fail)"),
    "C704": ("robot.transmission_cover", "each transmission spans every earlier bending region on both tubes over its "
             "actuation range and ends before its own notches (fail)"),
    "C705": ("robot.transmission_strain", "transmission peak strain at the largest curvature it follows ≤ its limit "
             "(warn) and ≤ ε_max (fail)"),
    "C706": ("robot.transmission_buckling", "transmission notch compression ≤ π²E·I_min/h² (fail)"),
    "C707": ("robot.transmission_stress", "transmission axial stress τ/A below the compressive limit (fail)"),
    "C801": ("loads.strain", "each design-file load case over the actuation range: peak strain (bending in and out of "
             "plane plus axial) ≤ ε_FS (warn) and ≤ ε_max (fail) (docs/loads.md)"),
    "C802": ("loads.buckling", "each load case: every compressed notch below π²E·I_min/h² with the loaded forces "
             "(fail)"),
    "C803": ("loads.closure", "each load case: no notch opening closes (fail); warn above 90 %"),
    "C804": ("loads.equilibrium", "each load case: the loaded solve finds a static state at every q checked (fail)"),
    "C805": ("requirements.stiffness", "smallest principal tip stiffness at q = 0 and at the design point ≥ "
             "requirements.min_tip_stiffness_N_mm (fail)"),
    "C806": ("requirements.capacity", "smallest load capacity along ±x, ±y, ±z of the tip frame at q = 0 ≥ "
             "requirements.min_capacity_N (fail)"),
}

#: codes whose ``limit`` is an upper bound of ``value`` (the rest are lower bounds, or windows: C103, C506)
UPPER_LIMIT_CODES = frozenset({"C705", "C706", "C707", "C102", "C104", "C201", "C202", "C203", "C204", "C301", "C401", "C402", "C403",
                               "C504", "C505", "C507", "C508", "C605", "C607", "C609", "C610", "C611",
                               "C801", "C802", "C803", "C804"})
_NO_UTILISATION = frozenset({"C103", "C506"})


@dataclass(frozen=True)
class CheckSettings:
    """Named thresholds of the checks, each with its reason."""

    #: strain limits are met within 1 %: the notch tables checked are printed to 0.01 mm, and ±0.005 mm of
    #: depth moves the peak strain of the Table I nitinol notches by ±1.8 % (the strain is known no better).
    strain_rel_tol: float = 0.01
    #: curvature loss δ/(|d| + δ) above which the clearance visibly flattens the shape (Sec. IV-C, Design 5).
    clearance_loss_warn: float = 0.20
    #: free rotation beyond this share of a facet lets the bending planes twist noticeably.
    rotation_warn_fraction: float = 0.25
    #: share of the closure curvature (and of 2/OD) above which a warning is given: little opening is left.
    closure_warn: float = 0.90
    #: smallest printable feature in nozzle diameters (two extrusion lines; the design method's default
    #: minimum backbone, cppr_fab.model.backbone).
    print_feature_nozzles: float = backbone.PRINT_FEATURE_NOZZLES
    #: smallest laser-cut feature in kerfs (a web narrower than a few kerfs burns through or warps).
    laser_feature_kerfs: float = backbone.LASER_FEATURE_KERFS
    #: actuation samples for the strain, buckling and closure sweeps (vectorised; ends always included).
    q_samples: int = 201
    #: chord error of the outlines used for the fit, mm: 10 nm, well below any clearance reported to 4 digits
    #: (the inscribed polygons under-estimate a circular gap by at most this); exact for squares and hexagons.
    #: Clearance windows are judged to this tolerance.
    fit_chord_mm: float = 1e-5
    #: a pull limit at or beyond Σh is evaluated at this share of Σh (q → Σh is the model's singular limit).
    pull_reach: float = 0.999


DEFAULT_SETTINGS = CheckSettings()


@dataclass(frozen=True)
class Check:
    """One check result. ``notch`` is 1-based (None for design-wide rules); ``value`` and ``limit``
    are the governing number and its limit (units in the message); ``extra`` holds further numbers
    as (key, value) pairs."""

    code: str
    name: str
    status: Status
    notch: int | None
    value: float | None
    limit: float | None
    message: str
    extra: tuple[tuple[str, float | str | bool | None], ...] = ()

    def to_dict(self) -> dict:
        """Plain JSON types: code, name, status, notch, value, limit, message, extra (object)."""
        return {
            "code": self.code,
            "name": self.name,
            "status": self.status,
            "notch": self.notch,
            "value": _num(self.value),
            "limit": _num(self.limit),
            "message": self.message,
            "extra": {k: _num(v) if isinstance(v, (float, int, np.floating)) and not isinstance(v, bool) else v
                      for k, v in self.extra},
        }


def utilisation(check: Check) -> float | None:
    """How much of its limit a result uses (1 = at the limit, > 1 beyond it), or None.

    value/limit for upper limits (:data:`UPPER_LIMIT_CODES`), limit/value for lower limits.
    """
    v, lim = check.value, check.limit
    if check.code in _NO_UTILISATION or v is None or lim is None:
        return None
    if check.code in UPPER_LIMIT_CODES:
        return v / lim if lim > 0 else (math.inf if v > 0 else 0.0)
    return lim / v if v > 0 else (0.0 if lim <= 0 else math.inf)


def _num(v):
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def result(code: str, status: Status, notch: int | None, value, limit, message: str, **extra) -> Check:
    """A :class:`Check` of rule ``code`` (its name from :data:`RULES`), numbers as plain floats."""
    return Check(code=code, name=RULES[code][0], status=status, notch=notch,
                 value=None if value is None else float(value), limit=None if limit is None else float(limit),
                 message=message, extra=tuple((k, _plain(v)) for k, v in extra.items()))


def _plain(v):
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, float, np.integer, np.floating)):
        return float(v)
    return v


def fmt(x: float, digits: int = 4) -> str:
    """A number for a message: ``digits`` significant figures, no trailing noise."""
    return f"{x:.{digits}g}"


def pct(x: float) -> str:
    """A share for a message, in per cent to 3 significant figures."""
    return f"{100 * x:.3g} %"


def exit_status(checks: Sequence[Check]) -> int:
    """0 when nothing fails, 1 when any check fails."""
    return 1 if any(c.status == "fail" for c in checks) else 0


def checks_to_json(checks: Sequence[Check]) -> list[dict]:
    """The ``checks`` array of report.json."""
    return [c.to_dict() for c in checks]

"""Transmission pairs of square and hexagonal tubes: the kept section by polygon clipping.

A transmission notch is a pair of equal flat cuts of depth g on opposite sides, its cut axis at
angle a in the segment's frame (:mod:`cppr_fab.model.transmission`). As built
(:func:`cppr_fab.fabrication.solids._cutter_polygon`, turned by a), each cut is the half-plane
beyond the line at distance e − g from the centre, e = ``section.half_extent`` (the across-flats
half extent) *in every orientation*. The section's outline does not turn with the cut, so the kept
section at angle a is

    K(a) = (outer polygon − bore polygon) ∩ {p : |p · u_a| ≤ e − g},   u_a = (cos a, sin a),

which is not "the a = 0 section turned": a hexagon's flats face ±x, so at a = 90° the cut faces
sit at e − g along its corner direction (its corners, at R = 2e/√3 > e, go even as g → 0). Both
outlines are exact polygons (:mod:`cppr_fab.model.outline`), so K(a) is exact: the outer and bore
polygons are clipped by the strip (each stays convex) and integrated by Green's theorem
(:func:`cppr_fab.model.section_polygons.polygon_properties`), the bore's part subtracted.

Everything is expressed in the *pair frame*: x' along the cut axis u_a, y' normal to it. K(a) is
point-symmetric about the centre, so its centroid is the centre (asserted). Its second-moment
tensor J = [[∫x'², ∫x'y'], [∫x'y', ∫y'²]] gives the bending stiffness for a bending direction at
angle ψ from the cut axis, I(ψ) = nᵀ J n with n = (cos ψ, sin ψ), and the extreme fibre
e(ψ) = max |v · n| over the vertices v of (outer polygon ∩ strip) — the kept region's outermost
points, since the bore lies strictly inside the outer outline. Units: mm, mm², mm⁴, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cppr_fab.model.outline import inner_polygon, outer_polygon
from cppr_fab.model.section_polygons import _clip_chain, polygon_properties
from cppr_fab.model.values import TubeSection

__all__ = ["PairSection", "g_max", "pair_section", "removed_perimeter", "uncut_pair"]

#: relative size (of e, e²·area scale) under which the kept section's centroid counts as the centre:
#: the exact polygons are point-symmetric, so only float64 rounding (~1e-16 per operation) remains
_CENTRE_TOL = 1e-9


@dataclass(frozen=True)
class PairSection:
    """The kept section of one transmission pair, in its pair frame (module docstring).

    ``area`` mm²; ``J`` (2, 2) second-moment tensor about the centre, mm⁴ (x' along the cut axis);
    ``vertices`` (N, 2) of the outer polygon ∩ strip, mm (the kept region's extreme points);
    ``angle`` the pair's cut-axis angle a in the segment frame, rad.
    """

    area: float
    J: np.ndarray
    vertices: np.ndarray
    angle: float

    def moment(self, psi) -> np.ndarray:
        """I(ψ) = nᵀ J n for bending directions ψ (rad, from the cut axis), mm⁴ (vectorised)."""
        c, s = np.cos(psi), np.sin(psi)
        return self.J[0, 0] * c * c + 2.0 * self.J[0, 1] * c * s + self.J[1, 1] * s * s

    def fibre(self, psi) -> np.ndarray:
        """e(ψ) = max over the kept vertices of |v · n|, mm (vectorised over ψ, rad from the cut axis)."""
        psi = np.asarray(psi, float)
        n = np.stack([np.cos(psi), np.sin(psi)], axis=-1)
        return np.abs(n @ self.vertices.T).max(axis=-1)

    def design_frame(self) -> np.ndarray:
        """J turned into the segment's (design) frame: R J Rᵀ with R the turn by ``angle``, mm⁴."""
        c, s = math.cos(self.angle), math.sin(self.angle)
        R = np.array([[c, -s], [s, c]])
        return R @ self.J @ R.T


def _turn(ring: np.ndarray, a: float) -> np.ndarray:
    """The ring's vertices in the frame turned by a (coordinates along u_a and its normal)."""
    c, s = math.cos(a), math.sin(a)
    return np.column_stack([ring[:, 0] * c + ring[:, 1] * s, -ring[:, 0] * s + ring[:, 1] * c])


def _strip(ring: np.ndarray, w: float) -> np.ndarray | None:
    """A convex CCW ring clipped to |x| ≤ w (a convex CCW ring), or None when nothing is left."""
    if ring[:, 0].max() <= -w or ring[:, 0].min() >= w:
        return None
    one = _clip_chain(ring, -w)  # x ≥ −w
    two = -_clip_chain(-one, -w)  # x ≤ w: the half-turned ring (still CCW) clipped at x ≥ −w
    return two


def _props(rings: list[tuple[np.ndarray, float]]) -> tuple[float, np.ndarray, np.ndarray]:
    """Area, first moments and second-moment tensor about the origin of signed convex rings."""
    A, S, J = 0.0, np.zeros(2), np.zeros((2, 2))
    for ring, sign in rings:
        p = polygon_properties([ring])
        c = np.array([p["cx"], p["cy"]])
        a = p["area"]
        A += sign * a
        S += sign * a * c
        J += sign * (np.array([[p["I_y"], p["I_xy"]], [p["I_xy"], p["I_x"]]]) + a * np.outer(c, c))
    return A, S, J


def g_max(section: TubeSection) -> float:
    """Deepest transmission cut, mm: e − wall/2, so the strip the pair keeps is at least one wall
    wide in every orientation (each bridge's outer boundary is then at least one wall long — the
    circle's backbone rule, each bridge keeping an outer arc of one wall, :func:`transmission.design_cut`)."""
    return section.half_extent - section.wall / 2


def pair_section(section: TubeSection, g: float, a: float) -> PairSection:
    """The kept section of a pair of flat cuts of depth g (mm) with its cut axis at angle a (rad).

    Square and hexagon only (their outlines are exact polygons). 0 < g ≤ :func:`g_max`; raises
    ValueError otherwise, or if the centroid is off the centre (it cannot be, the region is
    point-symmetric: a failure means the clipping is wrong).
    """
    if section.shape not in ("square", "hexagon"):
        raise ValueError(f"pair_section models square and hexagonal tubes, not {section.shape!r}")
    g = float(g)
    gm = g_max(section)
    if not (math.isfinite(g) and 0.0 < g <= gm * (1 + 1e-12)):
        raise ValueError(f"transmission cut depth g = {g!r} mm must be in (0, {gm:.6g}] (e − wall/2)")
    return _section(section, section.half_extent - g, float(a))


def uncut_pair(section: TubeSection) -> PairSection:
    """The uncut section in the same form (no strip), for the gaps between notches."""
    return _section(section, math.inf, 0.0)


def _section(section: TubeSection, w: float, a: float) -> PairSection:
    outer = _turn(outer_polygon(section, 1.0), a)  # exact polygons: chord_mm plays no part
    bore = _turn(inner_polygon(section, 1.0), a)
    if math.isfinite(w):
        outer = _strip(outer, w)
        bore = _strip(bore, w)
    assert outer is not None  # w = e − g ≥ wall/2 > 0
    rings = [(outer, 1.0)] + ([] if bore is None else [(bore, -1.0)])
    A, S, J = _props(rings)
    e = section.half_extent
    if not (A > 0 and np.all(np.abs(S) <= _CENTRE_TOL * A * e)):
        raise AssertionError(f"transmission pair section at {math.degrees(a):.6g}°: centroid "
                             f"{(S / A).tolist()} mm is off the centre (area {A!r} mm²)")
    J = 0.5 * (J + J.T)
    J.setflags(write=False)
    outer = np.ascontiguousarray(outer)
    outer.setflags(write=False)
    return PairSection(area=float(A), J=J, vertices=outer, angle=a)


def removed_perimeter(section: TubeSection, g: float, psi: float) -> float:
    """Length of the outer outline one flat cut of depth g (mm) centred at angle ψ (rad) removes: the
    outline beyond the line at e − g along u_ψ (the unwrapped pattern's cut width), mm. Across a flat
    it is the flat plus g on each side; across a hexagon's corner, 4(R − (e − g)) while the line
    stays on the corner's two edges."""
    ring = _turn(outer_polygon(section, 1.0), float(psi))
    w = section.half_extent - float(g)
    if ring[:, 0].max() <= w:
        return 0.0
    chain = _clip_chain(ring, w)
    return float(np.linalg.norm(np.diff(chain, axis=0), axis=1).sum())

"""External loads on a CPPR segment: value types, validation and their layout along the robot.

Frame: the **base frame** of the robot — origin at the proximal end of the outer tube, z along the
undeformed tube axis, the segment's bending plane x–z (model.md). Forces in N, moments in N·mm,
arc lengths in mm, gravity in m/s² (9.81 for the Earth). An arc length ``s`` is the position of a
material point along the **undeformed** robot, measured from the base (0 ≤ s ≤ S, S the outer tube's
length); a load at s moves with that point as the robot bends.

Gravity acts on both tubes of the robot between its base and its tip with their linear density
ρ·A (A of the uncut tube in the rigid parts, of each kept notch section in the notches); a tube
whose material has no density refuses gravity, naming ``density_g_cm3``. The inner tube's extension
beyond the outer tube's base (inside the actuator) carries no gravity load on the robot.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: kg/mm³ per g/cm³ (1 g/cm³ = 1e-3 g/mm³ = 1e-6 kg/mm³): ρ·A·g is then in N/mm with g in m/s²
KG_MM3_PER_G_CM3 = 1e-6


@dataclass(frozen=True)
class PointLoad:
    """A force (N) and moment (N·mm), base-frame components, at arc length ``s`` (mm; None: the tip)."""

    force: tuple[float, float, float]
    moment: tuple[float, float, float] = (0.0, 0.0, 0.0)
    s: float | None = None


@dataclass(frozen=True)
class LoadCase:
    """Point loads and an optional gravity vector (m/s², base frame)."""

    points: tuple[PointLoad, ...] = ()
    gravity: tuple[float, float, float] | None = None
    name: str = ""

    @property
    def is_zero(self) -> bool:
        g0 = self.gravity is None or not any(self.gravity)
        return g0 and all(not any(p.force) and not any(p.moment) for p in self.points)


# --------------------------------------------------------------------------- layout on the segment


@dataclass(frozen=True)
class Layout:
    """Loads as points attached to pieces of the segment (see :mod:`cppr_fab.model.statics`).

    ``piece`` (P,) index of the piece each load rides on, ``frac`` (P,) its position along that
    piece as a share of the piece's material length, ``s`` (P,) its arc length (mm, from the base),
    ``F`` (P, 3) N and ``M`` (P, 3) N·mm in the base frame.
    """

    piece: np.ndarray
    frac: np.ndarray
    s: np.ndarray
    F: np.ndarray
    M: np.ndarray


def attach(s_load: np.ndarray, starts: np.ndarray, lengths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Piece index and fraction of each arc length ``s_load`` (mm) on pieces given by their start
    arc lengths and material lengths (mm, in order from the base). A point on a boundary belongs to
    the piece it ends (so the tip rides on the last piece at fraction 1)."""
    s_load = np.asarray(s_load, float)
    idx = np.clip(np.searchsorted(starts, s_load, side="left") - 1, 0, starts.size - 1)
    frac = np.where(lengths[idx] > 0, (s_load - starts[idx]) / np.where(lengths[idx] > 0, lengths[idx], 1.0), 1.0)
    return idx, np.clip(frac, 0.0, 1.0)


def gravity_lumps(g: np.ndarray, starts: np.ndarray, lengths: np.ndarray, weight_per_mm: np.ndarray):
    """Gravity as one point force per piece at its middle: (s (P,), F (P, 3)).

    ``weight_per_mm`` (pieces,) is ρ_o A_o + ρ_i A_i in kg/mm. On a straight rigid piece the resultant
    at the middle is exact; on a bending element it is the midpoint rule, converging with the
    element count.
    """
    w = weight_per_mm * lengths  # kg
    return starts + 0.5 * lengths, w[:, None] * np.asarray(g, float)[None, :]


def density(material, what: str) -> float:
    """Density in g/cm³ of a tube's material, or ValueError naming ``density_g_cm3``."""
    rho = getattr(material, "density", None)
    if rho is None:
        raise ValueError(f"gravity needs the {what} tube's density: its material {material.name!r} has no "
                         "density_g_cm3 (give the material block a density_g_cm3 > 0)")
    return float(rho)

"""Tracking points: where the painted notch-base dots and the tip sit at each actuation, and the
paper's RMS shape error between measured and modelled points (Sec. IV-C).

The paper tracked dots painted on the centreline ridges at the base of every notch with a camera
looking along y. Seen along y, a ridge in the plane x = 0 projects onto the centreline, so a
tracking point is the centreline position at notch j's base (eq 13: the pose before notch j),
plus the tip at the end of the rigid tip. Frame (:mod:`cppr_fab.model.frames`): the robot base
frame by default — origin at the outer tube's proximal end, z along the unactuated tube axis, x
the bending direction (κ > 0 toward +x) — or ``notch1``, the paper's, with its origin at notch 1's
base (z smaller by ``base_length``); angles are the heading from +z toward +x in both.

Shape error (Sec. IV-C, unnumbered equation after Fig. 13)::

    err = (1 / L) · sqrt( Σ_{j=1..n} ‖P_j − P̂_j‖² / n )

P_j measured and P̂_j modelled positions of the n notch bases, L the robot length. Here L is the
length of the tracked robot along its centreline, from notch 1's base to the tip:
Σ (h_j + c) + tip_length (for a target design with no tip, the desired curve's length, which is
what Table II calls L_curve).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cppr_fab.model import frames
from cppr_fab.model import mechanics as mech
from cppr_fab.model.values import Design

__all__ = ["Tracking", "robot_length", "rms_shape_error", "tracking_points"]


@dataclass(frozen=True)
class Tracking:
    """Tracking points at m actuations of a robot with n notches (mm, rad).

    q (m,) actuation, mm; x, z, angle (m, n + 1): columns 0 … n − 1 are the bases of notches
    1 … n, column n is the tip, in ``frame`` (:data:`frames.FRAMES`); ``length`` is L of the shape
    error, mm.
    """

    q: np.ndarray
    x: np.ndarray
    z: np.ndarray
    angle: np.ndarray
    length: float
    frame: str = frames.DEFAULT

    @property
    def n(self) -> int:
        """Number of notches (tracking points without the tip)."""
        return self.x.shape[1] - 1


def robot_length(design: Design) -> float:
    """L of the shape error: centreline length from notch 1's base to the tip, Σ(h + c) + tip, mm."""
    assert design.notches is not None, "tracking needs a resolved notch table"
    return design.notches.segment_length() + design.tip_length


def tracking_points(design: Design, q, frame: str = frames.DEFAULT, direction="out") -> Tracking:
    """Notch-base and tip positions and headings at each actuation q (mm), eq 13, of the robot its
    ``calibration`` block describes (:func:`cppr_fab.model.as_built.model`; moving ``direction``),
    in ``frame`` (eq 13's own is ``notch1``; ``base`` adds ``base_length`` to z).

    Raises ValueError (from :func:`mechanics.solve_q`) for a q beyond the push or pull limit.
    """
    from cppr_fab.model import as_built

    dz = frames.origin_z("notch1", design.base_length) - frames.origin_z(frame, design.base_length)
    q = np.atleast_1d(np.asarray(q, dtype=np.float64))
    p, solve = as_built.model(design, direction)
    sh = mech.shape(p, solve(q), design.tip_length)
    for name, a in (("x", sh.x), ("z", sh.z), ("angle", sh.theta)):
        if not np.all(np.isfinite(a)):
            raise ValueError(f"tracking: non-finite {name} at q = {q.tolist()}")
    return Tracking(q=q, x=sh.x, z=sh.z + dz, angle=sh.theta, length=robot_length(design), frame=frame)


def rms_shape_error(measured, model, length: float) -> np.ndarray:
    """The paper's RMS shape error (Sec. IV-C), one value per configuration, as a share of L.

    measured, model : (m, n, 2) float, mm — positions (x, z) of the n notch bases in m
    configurations; length : L, mm. Returns (m,) err = sqrt(mean_j ‖P_j − P̂_j‖²) / L.
    """
    a = np.asarray(measured, dtype=np.float64)
    b = np.asarray(model, dtype=np.float64)
    if a.shape != b.shape or a.ndim != 3 or a.shape[2] != 2 or a.shape[1] == 0:
        raise ValueError(f"need two (m, n, 2) arrays of the same shape, got {a.shape} and {b.shape}")
    if not (np.isfinite(length) and length > 0):
        raise ValueError(f"robot length must be a positive number of mm, got {length}")
    sq = np.sum((a - b) ** 2, axis=2)  # ‖P_j − P̂_j‖², (m, n)
    return np.sqrt(sq.mean(axis=1)) / length

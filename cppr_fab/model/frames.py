"""The named frames every position is given in (docs/frames.md). Units: mm.

* ``base`` — the robot base frame, every command's default: origin at the proximal end of segment
  1's outer tube with z₀ = 0, z along the unactuated tube axis, x the direction segment 1 bends
  toward (κ > 0) at θ₁ = 0. It is the frame of the design files (notch bases at z_j, model.md), of
  the meshes (the design frame) and of the spatial kinematics (multisegment.md, F_base at z₀ = 0).
* ``notch1`` — the paper's frame (eq 13, Sec. IV-C): the base frame moved along z by segment 1's
  ``base_length`` b₁, so its origin is notch 1's base of the unactuated robot; axes unchanged. A
  fixed frame: z₀ and θ do not move it.

A point is taken from the base frame into a frame by subtracting that frame's origin,
(0, 0, :func:`origin_z`); directions and headings are the same in both.
"""

from __future__ import annotations

import numpy as np

__all__ = ["DEFAULT", "DESCRIPTIONS", "FRAMES", "from_base", "origin_z", "to_base"]

FRAMES = ("base", "notch1")
DEFAULT = "base"
DESCRIPTIONS = {
    "base": "robot base frame: origin at the proximal end of the outer tube (z0 = 0), z along the unactuated "
            "axis, x the bending direction at theta = 0",
    "notch1": "notch 1 frame (the paper's): origin at notch 1's base of the unactuated robot (z = base_length "
              "in the base frame), axes as the base frame",
}


def origin_z(frame: str, base_length: float) -> float:
    """z of ``frame``'s origin in the base frame, mm; ``base_length`` is segment 1's b₁ (mm)."""
    if frame not in FRAMES:
        raise ValueError(f"frame must be one of {', '.join(FRAMES)}, got {frame!r}")
    return float(base_length) if frame == "notch1" else 0.0


def from_base(points, frame: str, base_length: float) -> np.ndarray:
    """Points (…, 3) in the base frame, in ``frame`` (mm)."""
    p = np.array(points, dtype=float)
    p[..., 2] -= origin_z(frame, base_length)
    return p


def to_base(points, frame: str, base_length: float) -> np.ndarray:
    """Points (…, 3) given in ``frame``, in the base frame (mm)."""
    p = np.array(points, dtype=float)
    p[..., 2] += origin_z(frame, base_length)
    return p

"""Measures of a one-segment workspace for design-space exploration (docs/explore.md): the area
of the tip path turned about the base axis, and how much of a target region it covers. Pure
numpy; mm.

A single tube pair with its base turned through θ ∈ [0, 2π) sweeps the planar tip path (x, z)
about the base z axis: a surface of revolution.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Region:
    """Target points (N, 3) mm in the robot's base frame and the distance that counts as reached."""

    points: tuple[tuple[float, float, float], ...]
    tolerance_mm: float


def revolved_area(path_xz: np.ndarray) -> float:
    """Area (mm²) of the polyline ``path_xz`` (x, z) turned 360° about z: Σ 2π r̄ Δs per segment,
    exact for the polyline (each segment sweeps a frustum of area π (r₁ + r₂) Δs)."""
    r = np.abs(path_xz[:, 0])
    ds = np.hypot(np.diff(path_xz[:, 0]), np.diff(path_xz[:, 1]))
    return float(np.sum(np.pi * (r[:-1] + r[1:]) * ds))


def coverage(path_xz: np.ndarray, region: Region) -> float:
    """Share of ``region``'s points within its tolerance of the revolved polyline (module docstring)."""
    pts = np.asarray(region.points, float)
    rz = np.stack([np.hypot(pts[:, 0], pts[:, 1]), pts[:, 2]], axis=1)  # (N, 2)
    # the path's mirror too: a meridian plane holds the path at +x and at −x (θ and θ + π)
    half = np.concatenate([path_xz, path_xz * [-1.0, 1.0]])
    a, b = half[:-1], half[1:]
    seam = np.arange(len(a)) != len(path_xz) - 1  # no segment from the path's end to the mirror's start
    a, b = a[seam], b[seam]
    ab = b - a
    t = np.einsum("psk,sk->ps", rz[:, None, :] - a[None], ab) / np.maximum(np.einsum("sk,sk->s", ab, ab), 1e-300)
    near = a[None] + np.clip(t, 0.0, 1.0)[..., None] * ab[None]
    dist = np.linalg.norm(rz[:, None, :] - near, axis=-1).min(axis=1)
    return float(np.mean(dist <= region.tolerance_mm))

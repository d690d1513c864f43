"""Torsional compliance of a transmission pattern: bridges and the rings between them
(docs/loads.md, "Torsion of the transmission"; the derivation is written out there).

One period of a tube's pattern is a cell (two opposite cuts of length h leaving two bridges of
midline width b, wall t, at the midline radius R) and a ring of axial width w = gap. A torque T is
carried across a cell as two tangential forces F = T / (2R) (the bridges). The twist per period is,
in series (each term a compliance, rad/(N·mm)):

1. the cell's bridges, :func:`bridge_compliance`: their Saint-Venant twist in parallel with the
   couple they carry as fixed-guided beams (bending h³/(E t b³) and shear h/(G t b) each), as
   before, **plus their roots' rotation**: a beam of depth b built into an elastic body turns at the
   root by θ = c_r M / (E t b²), c_r = 16.67/π (W. J. O'Donnell, "The additional deflection of a
   cantilever due to the elasticity of the support", J. Appl. Mech. 27 (1960); the root correction
   of gear-tooth models; the coefficient as recalled, not re-read from the paper), so each bridge
   (end moments F h/2 at both ends) adds δ/F = h² c_r / (2 E t b²);
2. the ring's in-plane bending, :func:`ring_compliance`: the ring takes F at the two bridges of the
   cell on one side and gives it back at the two of the next cell, turned by α (the pattern's step,
   folded to [0, π/2]); a thin circular curved beam (EI = E w t³/12) loaded by these four tangential
   point forces, cut on its symmetry lines (shear zero there), its bending moment found by statics
   but for one redundant, and Castigliano's theorem; the bridges' torsion (G b t³/3 over h) holds the
   ring's section rotation at every bridge, a second redundant Q. Both redundants minimise the
   energy; the twist is ∂U/∂T;
3. the ring's own Saint-Venant twist, w / (G J_uncut).

Against the FEA of :mod:`cppr_fab.fea.torsion_cell` (the Sec. V pattern, both tubes, rings of 0.2,
1 and 3 mm) the period stiffness is within 12 % (docs/loads.md table); nothing in it is fitted.
Neglected: the ring's hoop stretch and shear (order (t/R)² of its bending), the bridges' axial
load. Circular rings; square and hexagonal tubes use their midline apothem as R (an estimate).
Units: mm, N, N·mm, rad.
"""

from __future__ import annotations

import math

import numpy as np

from cppr_fab.model import torsion

#: root rotation coefficient of a beam built into an elastic body, θ = c_r M / (E t b²) (O'Donnell 1960)
ROOT_ROTATION = 16.67 / math.pi

_XG, _WG = np.polynomial.legendre.leggauss(48)


def _gauss(a: float, b: float) -> tuple[np.ndarray, np.ndarray]:
    """Gauss–Legendre nodes and weights on [a, b]."""
    h = 0.5 * (b - a)
    return a + h * (_XG + 1.0), h * _WG


def bridge_angle(step: float) -> float:
    """Angle between the bridges of consecutive cells, folded to [0, π/2], rad."""
    a = math.fmod(abs(step), math.pi)
    return min(a, math.pi - a)


def ring_moment(alpha: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The statically determined part m₀(φ) of the ring's bending moment per F R on one piece of the
    ring, φ ∈ [−(π − α)/2, α/2] around a bridge at φ = 0 where F acts (tangential, +φ). The cuts
    lie on the loading's mirror lines, so their shear is zero and statics gives the hoop forces
    N₂ = F sin(α/2) at the far end; m₀ is the moment of that force (and of F beyond φ = 0).
    Returns (φ, weights, m₀, H) with H the step at the bridge (1 for φ > 0)."""
    b2 = 0.5 * alpha
    b1 = 0.5 * math.pi - b2
    s = math.sin(b2)
    pts = [_gauss(-b1, 0.0), _gauss(0.0, b2)] if b2 > 0 else [_gauss(-b1, 0.0)]
    phi = np.concatenate([p for p, _ in pts])
    w = np.concatenate([q for _, q in pts])
    H = (phi > 0).astype(float)
    # P(φ) = (cos φ, sin φ); the far-end force f₂ = −s e_t(−β₁) at P₂ = P(−β₁); F = e_y at (1, 0)
    p2 = np.array([math.cos(b1), -math.sin(b1)])
    f2 = -s * np.array([math.sin(b1), math.cos(b1)])
    dx, dy = p2[0] - np.cos(phi), p2[1] - np.sin(phi)
    m0 = dx * f2[1] - dy * f2[0] + H * (1.0 - np.cos(phi))
    return phi, w, m0, H


def ring_compliance(tube, b: float, h: float, gap: float, step: float) -> float:
    """Twist per torque of one ring's in-plane bending, rad/(N·mm) (module docstring, item 2):
    U = 2 F² R³/(E I) ∫ (m₀ + q H + μ)² dφ + q² F² R² h/(G J_b) per period (four ring pieces, two
    bridges), minimised over the redundants μ and q, and c = 2 U / T² with F = T / (2R)."""
    alpha = bridge_angle(step)
    if alpha == 0.0:
        return 0.0  # bridges in line: the ring passes the forces straight on
    E, G, t = tube.E, torsion.shear_modulus(tube.E), tube.wall
    R = _radius(tube)
    EI = E * gap * t**3 / 12.0
    Jb = b * t**3 / 3.0
    _, w, m0, H = ring_moment(alpha)
    a = 4.0 * R**3 / EI
    A = np.array([[a * (w @ H) + (2.0 * R**2 * h / (G * Jb) if Jb > 0 else 0.0), a * (w @ H)],
                  [a * (w @ H), a * w.sum()]])
    rhs = -a * np.array([w @ (m0 * H), w @ m0])
    q, mu = np.linalg.solve(A, rhs)
    M = m0 + q * H + mu
    U = 2.0 * R**3 / EI * (w @ (M * M)) + (q * q * R**2 * h / (G * Jb) if Jb > 0 else 0.0)
    return float(U / (2.0 * R**2))


def bridge_compliance(tube, b: float, J_cell: float, h: float) -> float:
    """Twist per torque of one cell's two bridges, rad/(N·mm) (module docstring, item 1)."""
    E, G, t = tube.E, torsion.shear_modulus(tube.E), tube.wall
    R = _radius(tube)
    if b <= 0:
        return h / (G * J_cell)
    per_bridge = h**3 / (E * t * b**3) + h / (G * t * b) + ROOT_ROTATION * h * h / (2.0 * E * t * b * b)
    return 1.0 / (G * J_cell / h + 2.0 * R * R / per_bridge)


def period_compliance(tube, b: float, J_cell: float, h: float, gap: float, step: float) -> float:
    """Twist per torque of one period (a cell and a ring), rad/(N·mm): items 1–3 in series."""
    G = torsion.shear_modulus(tube.E)
    ring = ring_compliance(tube, b, h, gap, step) if b > 0 else 0.0
    return bridge_compliance(tube, b, J_cell, h) + ring + gap / (G * torsion.closed_J(tube.section))


def _radius(tube) -> float:
    """Midline radius (circles) or apothem (square, hexagon), mm."""
    return tube.section.half_extent - tube.wall / 2.0

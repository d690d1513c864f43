"""Out-of-plane bending and torsional stiffness of notch pairs (docs/loads.md).

* Bending about the section's symmetry axis x (out of the bending plane): E·I_sym with
  I_sym = ∫y² dA of the kept section (:class:`sections.SectionProps`); the pair adds its tubes.
* Torsion, Saint-Venant:
  - an **open** thin-walled section (a notch whose cut opens the wall: a flat cut deeper than the
    wall, or any radial cut): J = b t³ / 3, b the length of the kept wall's midline
    (Timoshenko & Goodier, *Theory of Elasticity*, 3rd ed., §112 "thin-walled open sections";
    Roark's *Formulas for Stress and Strain*, Table 10.7 (thin-walled open sections));
  - a **closed** section (uncut, or a flat cut that does not reach the bore): the circular tube's exact
    polar moment J = π (r₁⁴ − r₂⁴) / 2; square and hexagonal tubes by Bredt–Batho,
    J = 4 A_m² t / p_m (A_m the area inside the wall's midline, p_m its length; Roark Table 10.7).
  - G = E / (2 (1 + ν)); the materials carry no Poisson ratio, so ν = 0.33 (:data:`NU`: NiTi ≈ 0.33,
    printed PLA/PETG/nylon 0.33–0.40; GJ scales with 1/(1 + ν), so 0.40 would lower it by 5 %).
Units: mm, N/mm², N·mm².
"""

from __future__ import annotations

import math

import numpy as np

from cppr_fab.model.sections import notch_section
from cppr_fab.model.values import TubeSection

NU = 0.33


def shear_modulus(E: float, nu: float = NU) -> float:
    """G = E / (2 (1 + ν)), N/mm²."""
    return E / (2.0 * (1.0 + nu))


def closed_J(section: TubeSection) -> float:
    """Torsion constant of the uncut tube, mm⁴ (module docstring)."""
    e, t = section.half_extent, section.wall
    if section.shape == "circle":
        r1, r2 = e, e - t
        return math.pi * (r1**4 - r2**4) / 2.0
    r = e - t / 2.0  # midline apothem
    if section.shape == "square":
        Am, pm = (2 * r) ** 2, 8 * r
    else:
        side = 2 * r / math.sqrt(3)
        Am, pm = 1.5 * math.sqrt(3) * side**2, 6 * side
    return 4.0 * Am * Am * t / pm


def kept_midline(section: TubeSection, cut: str, g) -> np.ndarray:
    """Length of the wall's midline a notch of size g keeps, mm (vectorised)."""
    g = np.asarray(g, float)
    e, t = section.half_extent, section.wall
    r = e - t / 2.0
    if cut == "radial":
        return 2.0 * (np.pi - g / section.od) * r
    xc = g - e  # the flat cut's plane: material with x < xc is removed
    if section.shape == "circle":
        return 2.0 * r * np.arccos(np.clip(xc / r, -1.0, 1.0))
    if section.shape == "square":
        a = 2 * r
        removed = np.where(xc > -r, a + 2.0 * np.clip(xc + r, 0.0, a), 0.0)
        return 4 * a - removed
    side = 2 * r / math.sqrt(3)
    removed = np.where(xc > -r, side + 2.0 * side * np.clip(xc + r, 0.0, 2 * r) / r, 0.0)
    return 6 * side - removed


def notch_J(section: TubeSection, cut: str, g) -> np.ndarray:
    """Torsion constant of a notched section, mm⁴: open b t³/3 once the cut opens the wall, else the
    closed tube's (module docstring)."""
    g = np.asarray(g, float)
    t = section.wall
    opened = (g > 0) if cut == "radial" else (g > t)
    return np.where(opened, kept_midline(section, cut, g) * t**3 / 3.0, closed_J(section))


def pair_GJ(design) -> np.ndarray:
    """(n,) G_o J_o + G_i J_i of every notch pair of a notch-table design, N·mm²."""
    rows = design.notches.rows
    out = 0.0
    for tube, gs in ((design.outer, [r.g_outer for r in rows]), (design.inner, [r.g_inner for r in rows])):
        out = out + shear_modulus(tube.E) * notch_J(tube.section, design.cut, gs)
    return np.asarray(out, float)


def out_of_plane_EI(design) -> np.ndarray:
    """(n,) E_o I_sym,o + E_i I_sym,i (bending about the section's x axis) of every notch pair, N·mm²."""
    rows = design.notches.rows
    out = 0.0
    for tube, gs in ((design.outer, [r.g_outer for r in rows]), (design.inner, [r.g_inner for r in rows])):
        out = out + tube.E * notch_section(tube.section, design.cut, np.array(gs, float)).I_sym
    return np.asarray(out, float)


def y_extent(section: TubeSection, cut: str, g) -> np.ndarray:
    """Largest |y| of the kept section (the out-of-plane strain fibre), mm (vectorised over g)."""
    g = np.asarray(g, float)
    e = section.half_extent
    if cut == "radial":
        th = np.pi - g / section.od
        return np.where(th >= np.pi / 2, e, e * np.sin(np.minimum(th, np.pi / 2)))
    xc = g - e
    if section.shape == "circle":
        return np.where(xc <= 0, e, np.sqrt(np.maximum(e * e - xc * xc, 0.0)))
    if section.shape == "square":
        return np.full(g.shape, e)
    R = 2 * e / math.sqrt(3)
    return np.where(xc <= 0, R, R - xc / math.sqrt(3))


def out_of_plane_strain_per_moment(design) -> np.ndarray:
    """(n,) peak bending strain per N·mm of out-of-plane moment in each notch pair: the tubes share
    the curvature κ_x = m / (E_o I_sym,o + E_i I_sym,i), strain κ_x · max(y_o, y_i), 1/(N·mm)."""
    rows = design.notches.rows
    y = np.maximum(y_extent(design.outer.section, design.cut, [r.g_outer for r in rows]),
                   y_extent(design.inner.section, design.cut, [r.g_inner for r in rows]))
    return y / out_of_plane_EI(design)

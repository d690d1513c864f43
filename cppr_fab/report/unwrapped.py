"""The unwrapped cut pattern of one tube (data for the report's pattern figure; pure numpy).

Positions are along the tube (z, design frame) and along its outer perimeter (s, from the +x
direction counter-clockwise seen from the tip, unwrapped at the outer surface), mm.
"""

from __future__ import annotations

import math

import numpy as np

from cppr_fab.fabrication.laser.contours import perimeter_position
from cppr_fab.model.design import Resolved
from cppr_fab.model.sections import flat_cut_arc_length
from cppr_fab.model.transmission import cut_width

__all__ = ["notch_pattern"]


def notch_pattern(resolved: Resolved, tube: str) -> dict:
    """Unwrapped cuts of one tube in the design frame (mm).

    Returns ``{"z0", "z1", "perimeter", "cuts": [(j, z_start, h, s_centre, arc), ...],
    "transmission": [(z_start, h, s_centre, arc), ...]}``. A notch cut is centred opposite the
    backbone at ψ = φ + π; a robot segment's transmission notch (``design.extras["transmission"]``)
    is a pair of cuts centred at ψ = a_j and a_j + π (none for a tube the pattern leaves uncut,
    g = 0). ``arc`` is the removed perimeter (:func:`~cppr_fab.model.transmission.cut_width`); s is
    the perimeter position of the cut's centre angle: P ψ / 2π for the notches (ψ = 0 or π, middles
    of flats, where it is exact) and :func:`~cppr_fab.fabrication.laser.contours.perimeter_position`
    for the transmission.
    """
    d = resolved.design
    sec = (d.outer if tube == "outer" else d.inner).section
    P = sec.circumference
    nt = d.notches
    zb = nt.z_bases(d.base_length)
    g_rows = np.array([r.g_outer if tube == "outer" else r.g_inner for r in nt.rows])
    arcs = flat_cut_arc_length(sec, g_rows) if d.cut == "flat" else g_rows  # notches are cut across flats
    cuts = []
    for j, row in enumerate(nt.rows):
        if not arcs[j] > 0:  # g_inner = 0: the inner tube is uncut at this notch
            continue
        psi = ((row.phi_outer if tube == "outer" else row.phi_inner) + math.pi) % (2 * math.pi)
        cuts.append((j + 1, zb[j], row.h, P * psi / (2 * math.pi), float(arcs[j])))  # ψ = 0 or π: exact
    trans = []
    pat = d.extras.get("transmission")
    g = 0.0 if pat is None else (pat.g_outer if tube == "outer" else pat.g_inner)
    if g > 0:
        for z, a in zip(pat.z_bases(), pat.angles()):
            for psi in (a % (2 * math.pi), (a + math.pi) % (2 * math.pi)):
                trans.append((float(z), pat.h, perimeter_position(sec, psi), cut_width(sec, pat.cut, g, psi)))
    z0 = 0.0 if tube == "outer" else -d.inner_extension
    return {"z0": z0, "z1": d.outer_length, "perimeter": P, "cuts": cuts, "transmission": trans}

"""The mesh budget a design file's resolution is held to, before anything is meshed (mm).

Checked when a design file is read (:mod:`cppr_fab.app.design_file`), so a chord error that would ask
for an unbounded mesh is refused naming ``resolution.chord_mm`` with the least chord that fits.
"""

from __future__ import annotations

import math

from cppr_fab.model.errors import Problem
from cppr_fab.model.outline import circle_segments
from cppr_fab.model.values import TubeSection

#: Mesh budget: triangles per tube (estimated before meshing) and segments per tessellated circle.
#: A million triangles is a 50 MB STL and some seconds of booleans; 2 000 segments tessellate a
#: 500 mm tube to 0.3 µm (the geometry checks compare every pair of outline vertices, so the
#: segment count is bounded by itself as well).
MAX_TRIANGLES = 1_000_000
MAX_CIRCLE_SEGMENTS = 2_000


def estimated_triangles(section: TubeSection, n_notches: int, chord_mm: float, ridges: bool) -> int:
    """An upper estimate of one tube mesh's triangles, before it is built.

    The stock is the outer and bore outlines extruded; every notch splits each of their segments
    along the tube (at most 4 triangles per outline segment per notch, 1.7-3.6 measured on the
    templates), and each notch adds its cut faces (8) and, on a tube with ridges, two ridges (48).
    """
    segments = sum(_segments(section, r, chord_mm) for r in (section.od / 2, section.od / 2 - section.wall))
    return (4 * segments + 8 + (48 if ridges else 0)) * (n_notches + 1)


def _segments(section: TubeSection, radius: float, chord_mm: float) -> int:
    if section.shape != "circle":
        return 4 if section.shape == "square" else 6
    return circle_segments(radius, chord_mm)


def mesh_budget_problems(sections, n_notches: int, chord_mm: float, ridges: bool, field: str) -> list[Problem]:
    """The chord error must not ask for more than :data:`MAX_CIRCLE_SEGMENTS` per circle or
    :data:`MAX_TRIANGLES` per tube; the problem states what the design would need."""
    out = []
    for which, sec in zip(("outer", "inner"), sections):
        if sec.shape != "circle":
            continue
        r = sec.od / 2
        n = circle_segments(r, chord_mm)
        if n > MAX_CIRCLE_SEGMENTS:
            least = r * (1 - math.cos(math.pi / MAX_CIRCLE_SEGMENTS))
            out.append(Problem(field, f"the {which} tube's circles would need {n} segments each at this chord error "
                               f"(at most {MAX_CIRCLE_SEGMENTS}): use chord_mm >= {least:.3g}", chord_mm))
            continue
        rid = ridges and which == "outer"
        t = estimated_triangles(sec, n_notches, chord_mm, rid)
        if t > MAX_TRIANGLES:
            from scipy.optimize import brentq

            # the least chord within budget: the estimate falls with the chord in steps, so the root of
            # (estimate − budget − ½) in log-chord is the step where it drops under the budget
            log_c = brentq(lambda u: estimated_triangles(sec, n_notches, math.exp(u), rid) - MAX_TRIANGLES - 0.5,
                           math.log(chord_mm), math.log(r), xtol=1e-12)
            hi = math.exp(log_c) * (1 + 1e-9)
            out.append(Problem(field, f"the {which} tube would need about {t:,} triangles at this chord error with "
                               f"{n_notches} notches (budget {MAX_TRIANGLES:,} per tube): use chord_mm >= {hi:.3g}",
                               chord_mm))
    return out

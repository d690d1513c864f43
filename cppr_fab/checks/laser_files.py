"""Rule C611, fabrication: a laser design's files cut what its meshes show.

:func:`laser_checks` judges the read-back of each tube's DXF and G-code against that tube's mesh
(:func:`cppr_fab.fabrication.laser_verify.verify_laser_files`); ``build`` runs it after writing the
files, ``check`` writes none and so has no C611.
"""

from __future__ import annotations

import math

from cppr_fab.checks.rules import Check, fmt, result

#: mismatches named in full in the message (the rest are counted)
SHOWN = 3


def laser_checks(verified: dict) -> list[Check]:
    """C611, one per tube. ``verified``: tube name → :class:`~cppr_fab.fabrication.laser_verify.
    LaserVerification`. The value is the worst deviation over the files as a share of its bound
    (limit 1; none when a cut or an opening has no partner)."""
    out = []
    for tube, v in verified.items():
        parts = [f"{f.file} {f.matched} of {f.cuts} cuts on an opening, worst {f.quantity} off by "
                 f"{f.deviation_mm:.3g} mm (bound {f.bound_mm:.3g} mm, cut at X {fmt(f.x_mm)} mm)" for f in v.files]
        summary = f"{tube} tube's laser files vs the {v.openings} openings of its mesh: " + "; ".join(parts)
        problems = v.problems
        if problems:
            more = f" and {len(problems) - SHOWN} more" if len(problems) > SHOWN else ""
            msg = f"{len(problems)} mismatches: " + "; ".join(problems[:SHOWN]) + more + f" — {summary}"
        elif not v.holds:
            msg = "a cut lies beyond the tessellation bound — " + summary
        else:
            msg = summary
        share = max((f.share for f in v.files), default=0.0)
        out.append(result("C611", "pass" if v.holds else "fail", None, share if math.isfinite(share) else None, 1.0,
                          msg, tube=tube, mesh_openings=v.openings, mismatches=len(problems)))
    return out

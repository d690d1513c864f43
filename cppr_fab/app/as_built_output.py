"""What the commands say and add when a design (or a robot segment) carries a ``calibration``
block (docs/as-built.md): one line naming the terms of the robot as built, the JSON block, and
``simulate``'s hysteresis band (both shapes at each q with friction, and ``--figure``'s PNG).
Without a block nothing is printed or added, so those outputs stay byte for byte as they were."""

from __future__ import annotations

import math
import sys

__all__ = ["note", "robot_note", "say", "json_block", "robot_json", "band", "band_csv", "band_json"]


def note(design, what: str) -> str | None:
    """``as built (<what>): <terms> — calibration block (docs/as-built.md)``, None without a block."""
    if not design.extras.get("calibration"):
        return None
    from cppr_fab.model import as_built as ab

    return f"as built ({what}): {ab.describe(ab.terms(design))} — calibration block (docs/as-built.md)"


def robot_note(designs, what: str) -> str | None:
    """One line for a robot's segments: each calibrated segment's terms, or None when none is."""
    from cppr_fab.model import as_built as ab

    parts = [f"segment {k + 1}: {ab.describe(ab.terms(d))}" for k, d in enumerate(designs)
             if d.extras.get("calibration")]
    if not parts:
        return None
    return f"as built ({what}): {'; '.join(parts)} — calibration blocks (docs/as-built.md)"


def say(line: str | None, to_stderr: bool) -> None:
    """Print ``line`` (nothing for None): on stderr when stdout carries JSON."""
    if line:
        print(line, file=sys.stderr if to_stderr else sys.stdout)


def json_block(design, direction: str | None = None) -> dict:
    """``{"calibration": {block, terms[, direction]}}`` for a command's JSON, {} without a block."""
    if not design.extras.get("calibration"):
        return {}
    from cppr_fab.model import as_built as ab

    out = {"block": dict(design.extras["calibration"]), "terms": ab.describe(ab.terms(design))}
    if direction is not None:
        out["direction"] = direction
    return {"calibration": out}


def robot_json(designs, direction: str | None = None) -> dict:
    """``{"calibration": [per segment {block, terms} or None]}`` when any segment has a block, else {}."""
    if not any(d.extras.get("calibration") for d in designs):
        return {}
    out = [json_block(d).get("calibration") for d in designs]
    return {"calibration": out, **({"direction": direction} if direction else {})}


def band(args, design, qs):
    """``simulate --q``'s two shapes, (moving out, coming back) :class:`Tracking` in ``args.frame``,
    when the design's calibration block has friction and ``--shape`` or ``--figure`` asks for them
    (else None); ``--figure`` is written here (drawn for any design: without friction the two
    shapes coincide and the figure says so)."""
    if not (args.shape or args.figure):
        return None
    from cppr_fab.model import as_built as ab
    from cppr_fab.model.tracking import tracking_points

    friction = ab.terms(design).friction if design.extras.get("calibration") else 0.0
    pair = tuple(tracking_points(design, qs, args.frame, direction=s) for s in ("out", "back"))
    if args.figure:
        from cppr_fab.app.output import write_file_atomic
        from cppr_fab.report.calibration import figure_band

        write_file_atomic(args.figure, figure_band(design.name, *pair, friction))
    return pair if friction > 0 else None


def band_csv(out, back) -> str:
    """Both shapes as compare's CSV plus calibrate's ``pass`` column (1 moving out, 2 coming back):
    the file ``calibrate`` reads."""
    from cppr_fab.app.tracking_io import tracking_csv

    lines = []
    for k, tr in ((1, out), (2, back)):
        rows = tracking_csv(tr).splitlines()
        if not lines:
            lines.append(rows[0] + ",pass")
        lines += [r + f",{k}" for r in rows[1:]]
    return "\n".join(lines) + "\n"


def band_json(out, back) -> list[dict]:
    """Per q: both shapes' points and the band's width, the tip distance and the largest notch-base
    distance between them, mm."""
    from cppr_fab.app.tracking_io import tracking_json

    a, b = (tracking_json(t)["configurations"] for t in (out, back))
    res = []
    for i, (ca, cb) in enumerate(zip(a, b)):
        dist = [math.hypot(out.x[i, k] - back.x[i, k], out.z[i, k] - back.z[i, k]) for k in range(out.n + 1)]
        res.append({"points_out": ca["points"], "points_back": cb["points"], "tip_distance_mm": float(dist[-1]),
                    "max_notch_distance_mm": float(max(dist[:-1]))})
    return res

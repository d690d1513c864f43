"""Which tube pair ``cppr-fab calibrate`` fits: the design of a single-segment file, or segment K
of a robot file (``--segment K``), measured with every other segment held straight (q = 0,
θ = 0) so that its notch bases lie in the robot base frame's x–z plane, as ``compare`` reads a
tube pair's (docs/as-built.md)."""

from __future__ import annotations

from pathlib import Path

__all__ = ["segment_to_fit"]


def segment_to_fit(path: Path, segment: int | None, load_single):
    """(resolved design, coupled pairs or None, 0-based segment index in the file's ``segments`` or
    None, output name). DesignError naming ``--segment`` when it is missing for a robot of several
    segments or outside 1 … m."""
    import json

    from cppr_fab.app.cli_common import load_robot_file
    from cppr_fab.model.errors import DesignError, Problem

    robot = load_robot_file(path)
    data = json.loads(Path(path).read_text(encoding="utf-8-sig"))
    m = robot.m
    if "segments" not in data:
        if segment not in (None, 1):
            raise DesignError(Problem("--segment", "the design file has one tube pair (no segments): leave "
                                      "--segment out or give 1", segment))
        from cppr_fab.model.design import resolve

        r = resolve(load_single(path))
        return r, None, None, r.design.name
    if segment is None and m > 1:
        raise DesignError(Problem("--segment", f"the robot has {m} segments: name the one measured with --segment K "
                                  f"(1 … {m}, 1 the proximal)"))
    k = 1 if segment is None else segment
    if not 1 <= k <= m:
        raise DesignError(Problem("--segment", f"must be a segment of the robot, 1 … {m}", segment))
    from cppr_fab.model.calibration import held_pairs
    from cppr_fab.model.robot import resolve_robot

    rr = resolve_robot(robot)
    return rr.segments[k - 1].resolved, held_pairs(rr, k - 1), k - 1, robot.name

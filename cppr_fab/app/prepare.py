"""Validation that needs the resolved notch table: the geometry and laser rules.

Run by ``build`` and ``check`` before anything is written. Problems with the design's settings
(laser block) are a DesignError; a notch table the geometry cannot hold is InfeasibleDesign.
"""

from __future__ import annotations

from cppr_fab.model.design import Resolved
from cppr_fab.model.errors import DesignError, InfeasibleDesign


def validate_resolved(resolved: Resolved) -> None:
    """Raise for a design the geometry cannot hold or whose laser settings are unusable."""
    from cppr_fab.fabrication.feasibility import geometry_problems

    d = resolved.design
    if d.extras.get("loads"):  # a one-segment robot file's at_mm (the pair's length is known now)
        from cppr_fab.checks.robot_load_cases import arc_problems

        problems = arc_problems(d.extras["loads"], d.outer_length)
        if problems:
            raise DesignError(problems)
    if d.fabrication.method == "laser":
        from cppr_fab.fabrication.laser import laser_problems

        problems = laser_problems(d)
        if problems:
            raise DesignError(problems)
    problems = geometry_problems(d)
    if problems:
        raise InfeasibleDesign(problems)

"""Design checks: every rule a CPPR design must meet, as data.

Each rule has a stable code (grouped by hundreds: 1xx fit and clearance, 2xx buckling and axial
compression, 3xx strain, 4xx notch closure and self-contact, 5xx model validity, 6xx fabrication)
and a stable dotted name; :data:`RULES` (in :mod:`.rules`) lists them all with the rule in words. A
result is a frozen :class:`Check` carrying the status ("pass" | "warn" | "fail"), the notch it
concerns (1-based, or None), the governing value and limit, and a one-line message with the
numbers. Rendering is elsewhere (:mod:`cppr_fab.report.markdown`); nothing here does I/O.

Per-notch rules give one result per notch, in notch order; results come in code order, so the
list is deterministic. ``fail`` means the design breaks a hard limit (it will not fit, buckle,
over-strain, close a notch, cannot be fabricated or the model cannot describe it); ``warn`` means it
leaves a recommendation or a window (model-accuracy guidance of the paper's Secs. II-A, II-G and VI,
clearance windows, safety factors).

One module per rule group, each with ``run(resolved, sweep, settings) -> list[Check]`` in code
order: :mod:`.clearance` (1xx), :mod:`.buckling` (2xx), :mod:`.strain` (3xx), :mod:`.closure` (4xx),
:mod:`.validity` (5xx), :mod:`.fabrication` (6xx; C611, the laser files against the meshes, in
:mod:`.laser_files`). A new group is a new module listed in
:data:`GROUPS` and its codes added to :data:`RULES`. :mod:`.actuation` holds the actuation range and
the sweep of equilibria over it that every group (and the report) reads.
"""

from __future__ import annotations

from cppr_fab.checks import buckling, clearance, closure, fabrication, loads, strain, validity
from cppr_fab.checks.actuation import Sweep, actuation_range, q_range_to_json, sweep
from cppr_fab.checks.buckling import compressive_limit
from cppr_fab.checks.clearance import free_rotation, min_gap
from cppr_fab.checks.closure import closure_curvature
from cppr_fab.checks.fabrication import mesh_checks
from cppr_fab.checks.laser_files import laser_checks
from cppr_fab.checks.rules import (DEFAULT_SETTINGS, RULES, STATUSES, UPPER_LIMIT_CODES, Check, CheckSettings,
                                   Status, checks_to_json, exit_status, utilisation)
from cppr_fab.model.design import Resolved

__all__ = [
    "RULES",
    "STATUSES",
    "Status",
    "Check",
    "CheckSettings",
    "DEFAULT_SETTINGS",
    "GROUPS",
    "Sweep",
    "actuation_range",
    "sweep",
    "run_checks",
    "mesh_checks",
    "laser_checks",
    "exit_status",
    "checks_to_json",
    "q_range_to_json",
    "min_gap",
    "free_rotation",
    "closure_curvature",
    "compressive_limit",
    "utilisation",
    "UPPER_LIMIT_CODES",
]

#: the rule groups in code order; each returns its own results in code order (notch order within a code)
GROUPS = (clearance.run, buckling.run, strain.run, closure.run, validity.run, fabrication.run, loads.run)
#: the groups that judge the design as cut even when a calibration block describes it as built
#: (docs/as-built.md): the fit of the tubes, what can be made, the loaded solve (the paper's model)
AS_CUT = (clearance.run, fabrication.run, loads.run)


def run_checks(resolved: Resolved, settings: CheckSettings = DEFAULT_SETTINGS,
               sw: Sweep | None = None) -> list[Check]:
    """Every check of a resolved design, in code order (per-notch rules in notch order). Pure.

    ``sw``: the sweep of ``resolved`` with these settings, when the caller already has it.
    """
    sw = sweep(resolved, settings.q_samples, settings) if sw is None else sw
    cut = sw if sw.nominal is None else sw.nominal  # a calibrated design: fit and fabrication as cut
    return [c for group in GROUPS for c in group(resolved, cut if group in AS_CUT else sw, settings)]

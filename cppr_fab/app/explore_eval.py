"""One exploration candidate evaluated, without files: variables → design → resolve → checks →
objectives (docs/explore.md).

:func:`evaluate` is pure: the same space and candidate give the same row, bit for bit, in this
process or on any Dask worker (no clock, no random state but the workspace's fixed seed). A row
holds the candidate's variables, its objectives (named like report.json's paths), the codes of the
checks that fail or warn, and :func:`design_hash` of the design file it stands for. A candidate
that cannot be designed (invalid or infeasible) is a row too, with its status and the first
problem's field and message, and no objectives.

Objectives (units in :data:`OBJECTIVES`), all over the checks' actuation range (the sweep of
``cppr_fab.checks.actuation``), the tip in the robot's base frame at θ = 0 (x–z plane):

* ``workspace.reach_mm``: the largest distance of the tip from the base axis, max |x|;
* ``workspace.tip_angle_range_deg``: max − min of the tip angle;
* ``workspace.area_mm2``: the area of the surface the tip path sweeps turned 360° about the base
  axis (the one-segment workspace), Pappus: A = 2π ∫ |x| ds along the sampled path
  (:mod:`cppr_fab.model.workspace_measures`);
* ``workspace.volume_mm3.convex_hull`` / ``.voxel``: report.json's workspace estimators
  (:func:`cppr_fab.model.workspace.workspace`, ``workspace_samples`` samples);
* ``workspace.target_coverage``: the share of the target region's points within ``tolerance_mm``
  of that surface; a surface of revolution is nearest a point in the point's own meridian plane, so
  the distance is the planar one from (√(x²+y²), z) to the tip path's polyline (exact for it);
* ``q_range.peak_strain``, ``q_design``, ``tau_design_N``, ``target_fit.max_position_error_mm``:
  as in report.json; ``tubes_stock.inner.lumen_mm``: the inner tube's bore across (mm).
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import re
from typing import Any

import numpy as np

from cppr_fab.model.workspace_measures import Region, coverage, revolved_area  # noqa: F401 (the row's types)

#: objective path → (unit, what it is, default goal)
OBJECTIVES: dict[str, tuple[str, str, str]] = {
    "workspace.reach_mm": ("mm", "largest tip distance from the base axis over the actuation range", "max"),
    "workspace.tip_angle_range_deg": ("deg", "tip angle range over the actuation range", "max"),
    "workspace.area_mm2": ("mm^2", "area of the tip path turned 360 deg about the base axis", "max"),
    "workspace.volume_mm3.convex_hull": ("mm^3", "convex hull of the sampled workspace (report.json)", "max"),
    "workspace.volume_mm3.voxel": ("mm^3", "occupied voxels of the sampled workspace (report.json)", "max"),
    "workspace.target_coverage": ("1", "share of the target region's points within tolerance_mm of the workspace",
                                  "max"),
    "q_range.peak_strain": ("1", "peak edge strain over the actuation range (report.json)", "min"),
    "tubes_stock.inner.lumen_mm": ("mm", "the inner tube's bore across", "max"),
    "q_design": ("mm", "design actuation (report.json)", "min"),
    "tau_design_N": ("N", "tension at the design point (report.json)", "min"),
    "target_fit.max_position_error_mm": ("mm", "largest distance of the designed shape from the target's samples",
                                         "min"),
    "laser.beam_on_time_s": ("s", "beam-on time of both tubes' laser jobs (the sum of the next two)", "min"),
    "laser.tubes.outer.beam_on_time_s": ("s", "the outer tube's laser job's beam-on time (report.json)", "min"),
    "laser.tubes.inner.beam_on_time_s": ("s", "the inner tube's laser job's beam-on time (report.json)", "min"),
    "stiffness.tip_N_mm": ("N/mm", "softest principal translational tip stiffness at q = 0 (report.json "
                           "stiffness.at[0]; a robot: stiffness.softest_N_mm.min)", "max"),
    "stiffness.tip_design_N_mm": ("N/mm", "softest principal translational tip stiffness at q_design (report.json "
                                  "stiffness.at[-1])", "max"),
    "stiffness.capacity_N": ("N", "smallest tip-force capacity to failure along +-x, +-y, +-z of the tip frame at "
                             "q = 0 (cppr-fab stiffness: capacity[].fail_N)", "max"),
    "stiffness.capacity_warn_N": ("N", "smallest tip force that brings the peak strain to strain_design along "
                                  "+-x, +-y, +-z of the tip frame at q = 0 (cppr-fab stiffness: capacity[].warn_N)",
                                  "max"),
}

#: a single pair's objectives computed only for a space that asks for them (each group's cost per
#: candidate, bench/bench_explore.py, docs/benchmarks.md): the workspace volume estimators' sampled
#: workspace (~17 % of a candidate), the laser jobs (~0.01 s), the tip compliance at q = 0 and q_design
#: (~0.05 s), the six capacity searches of loaded solves (2-10 s); a robot's workspace is always sampled
COSTLY: dict[str, str] = {
    "workspace.volume_mm3.convex_hull": "volume", "workspace.volume_mm3.voxel": "volume",
    "laser.beam_on_time_s": "laser", "laser.tubes.outer.beam_on_time_s": "laser",
    "laser.tubes.inner.beam_on_time_s": "laser", "stiffness.tip_N_mm": "stiffness",
    "stiffness.tip_design_N_mm": "stiffness", "stiffness.capacity_N": "capacity",
    "stiffness.capacity_warn_N": "capacity",
}

STATUSES = ("pass", "warn", "fail", "infeasible", "invalid")


def canonical_json(data: Any) -> str:
    """Sorted keys, no spaces, floats as Python's shortest repr: the same dict, the same text."""
    return json.dumps(data, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)


def design_digest(design: dict) -> bytes:
    """SHA-256 (32 bytes) of the canonical JSON of a design file without its name: equal designs, one digest."""
    return hashlib.sha256(canonical_json({k: v for k, v in design.items() if k != "name"}).encode()).digest()


def design_hash(design: dict) -> str:
    """:func:`design_digest` in hex (the rows' ``hash``)."""
    return design_digest(design).hex()


def candidate_digest(base: dict, values: dict[str, Any]) -> bytes:
    """:func:`design_digest` of a candidate's design (:func:`candidate_design`)."""
    return design_digest(candidate_design(base, values))


_TOKEN = re.compile(r"([^.\[\]]+)|\[(\d+)\]")


def path_tokens(path: str) -> list:
    """``segments[1].target.beta`` → ["segments", 1, "target", "beta"]."""
    return [int(i) if i else k for k, i in _TOKEN.findall(path)]


def set_path(data: dict, path: str, value: Any) -> None:
    """Set ``a.b[k].c`` in nested dicts and lists (every level but the last must exist)."""
    *head, last = path_tokens(path)
    for key in head:
        data = data[key]
    data[last] = value


def candidate_design(base: dict, values: dict[str, Any], name: str | None = None) -> dict:
    """The design file of one candidate: ``base`` with each variable's value at its path.

    ``tubes`` (``segments[k].tubes`` in a robot) is a pair ``{"outer": {"od", "wall"}, "inner": {...}}``
    and sets both tubes' od and wall (their materials and backbones stay as the base gives them).
    """
    d = copy.deepcopy(base)
    for path, v in values.items():
        if path.split(".")[-1] == "tubes":
            holder = d
            for key in path_tokens(path)[:-1]:
                holder = holder[key]
            for which in ("outer", "inner"):
                holder[f"{which}_tube"].update({"od": v[which]["od"], "wall": v[which]["wall"]})
        else:
            set_path(d, path, v)
    if name is not None:
        d["name"] = name
    return d


def _planar_tip_path(rr, q: np.ndarray) -> np.ndarray:
    from cppr_fab.model import kinematics as kin

    return kin.forward(rr, kin.joints(0.0, q[:, None], np.zeros((q.size, 1)))).tip_position[:, [0, 2]]


def groups(paths) -> frozenset[str]:
    """The :data:`COSTLY` groups the objective and constraint ``paths`` need."""
    return frozenset(COSTLY[p] for p in paths if p in COSTLY)


def _laser_times(design) -> dict[str, float]:
    from cppr_fab.fabrication.laser import laser_sheet

    tubes = laser_sheet(design)["tubes"]
    out = {f"laser.tubes.{t}.beam_on_time_s": float(tubes[t]["beam_on_time_s"]) for t in ("outer", "inner")}
    return {"laser.beam_on_time_s": sum(out.values()), **out}


def _stiffness(resolved) -> dict[str, float]:
    """The softest principal stiffness at q = 0 and q_design, as build's report.json gives them."""
    from cppr_fab.checks.stiffness import stiffness_at

    return {"stiffness.tip_N_mm": stiffness_at(resolved, 0.0)["principal_stiffness_N_mm"][0],
            "stiffness.tip_design_N_mm": stiffness_at(resolved, float(resolved.q))["principal_stiffness_N_mm"][0]}


def _capacity(design) -> dict[str, float | None]:
    """The smallest failure and warning capacities along ±x, ±y, ±z of the tip frame at q = 0, as
    ``cppr-fab stiffness DESIGN --q 0`` lists them (no gravity, rigid actuator, its default elements);
    None when every direction is beyond the search's cap."""
    from cppr_fab.checks import load_capacity as lc
    from cppr_fab.model import statics as stx

    rows, _ = lc.tip_frame_capacities(design, stx.chain(design, 0.0))  # the stiffness command's own rows
    caps = [(r["fail_N"], r["warn_N"]) for r in rows]
    low = lambda vs: min((v for v in vs if v is not None), default=None)  # noqa: E731
    return {"stiffness.capacity_N": low(f for f, _ in caps), "stiffness.capacity_warn_N": low(w for _, w in caps)}


def objectives(resolved, sw, region: Region | None, workspace_samples: int,
               costly: frozenset[str] = frozenset()) -> dict[str, float | None]:
    """Every objective of :data:`OBJECTIVES` for a resolved design (None where it does not apply),
    those of :data:`COSTLY` only for the groups in ``costly`` (None for the others)."""
    from cppr_fab.app.build import target_fit
    from cppr_fab.checks import q_range_to_json
    from cppr_fab.model.robot import robot_from_resolved
    from cppr_fab.model.workspace import workspace

    rr = robot_from_resolved(resolved)
    path = _planar_tip_path(rr, sw.q)
    theta = sw.shape.theta[:, -1]
    fit = target_fit(resolved)
    inner = resolved.design.inner.section
    out = {
        "workspace.reach_mm": float(np.abs(path[:, 0]).max()),
        "workspace.tip_angle_range_deg": float(np.degrees(theta.max() - theta.min())),
        "workspace.area_mm2": revolved_area(path),
        "workspace.target_coverage": None if region is None else coverage(path, region),
        "q_range.peak_strain": q_range_to_json(resolved, sw)["peak_strain"],
        "tubes_stock.inner.lumen_mm": 2 * inner.inner_half_extent,
        "q_design": float(resolved.q),
        "tau_design_N": float(resolved.tau),
        "target_fit.max_position_error_mm": None if fit is None else fit["max_position_error_mm"],
    }
    out.update(dict.fromkeys(COSTLY))
    if "volume" in costly:
        ws = workspace(rr, samples=workspace_samples)
        out.update({"workspace.volume_mm3.convex_hull": ws.hull_volume_mm3,
                    "workspace.volume_mm3.voxel": ws.voxel_volume_mm3})
    if "laser" in costly and resolved.design.fabrication.method == "laser":
        out.update(_laser_times(resolved.design))
    if "stiffness" in costly:
        out.update(_stiffness(resolved))
    if "capacity" in costly:
        out.update(_capacity(resolved.design))
    return {k: (v if v is None or math.isfinite(v) else None) for k, v in out.items()}


def evaluate(base: dict, values: dict[str, Any], region: Region | None = None,
             workspace_samples: int = 1024, costly: frozenset[str] = frozenset()) -> dict[str, Any]:
    """One candidate's row (module docstring): ``hash``, ``status`` (:data:`STATUSES`), ``failed`` and
    ``warned`` check codes (sorted, unique), ``problem`` (field: message of an invalid or infeasible
    design, else None) and ``objectives`` (path → value or None; the :data:`COSTLY` groups only in
    ``costly``, :func:`groups` of the space's objectives)."""
    from cppr_fab import checks
    from cppr_fab.app.design_file import parse_design
    from cppr_fab.app.prepare import validate_resolved
    from cppr_fab.model.design import resolve
    from cppr_fab.model.errors import DesignError, InfeasibleDesign

    design = candidate_design(base, values)
    row: dict[str, Any] = {"hash": design_hash(design), "status": "pass", "failed": [], "warned": [],
                           "problem": None, "objectives": dict.fromkeys(OBJECTIVES)}
    try:
        if "segments" in design:
            return _evaluate_robot(design, row, region, workspace_samples, costly)
        resolved = resolve(parse_design(design))
        validate_resolved(resolved)
    except DesignError as e:
        row["status"] = "infeasible" if isinstance(e, InfeasibleDesign) else "invalid"
        row["problem"] = str(e.problems[0]) if e.problems else e.kind
        return row
    except (ArithmeticError, ValueError) as e:  # a root find the model could not close
        row["status"] = "infeasible"
        row["problem"] = f"model: {e}"
        return row
    sw = checks.sweep(resolved)
    results = checks.run_checks(resolved, sw=sw)
    row["failed"] = sorted({c.code for c in results if c.status == "fail"})
    row["warned"] = sorted({c.code for c in results if c.status == "warn"})
    row["status"] = "fail" if row["failed"] else ("warn" if row["warned"] else "pass")
    row["objectives"] = objectives(resolved, sw, region, workspace_samples, costly)
    return row


def _evaluate_robot(design: dict, row: dict, region: Region | None, workspace_samples: int,
                    costly: frozenset[str] = frozenset()) -> dict:
    """:func:`evaluate` of a robot file (several segments): every segment's checks and the robot's.

    Its objectives come from the sampled workspace (:func:`cppr_fab.model.workspace.workspace`, all
    joints): reach the largest tip distance from the base axis, the tip angle range twice the tip
    direction cone's half angle, coverage the share of target points within tolerance of a sampled
    tip (an estimate that grows with ``workspace_samples``), the peak strain the largest over the
    segments' actuation ranges, the lumen the innermost bore, the tip stiffness the softest over the
    robot build's 16 samples of that workspace (report.json ``stiffness.softest_N_mm.min``, the same
    number with ``workspace_samples`` 4096, the build's); no revolved area, design point, fit, laser
    time or capacity.
    """
    from scipy.spatial import cKDTree

    from cppr_fab import checks
    from cppr_fab.app.prepare import validate_resolved
    from cppr_fab.app.robot_file import parse_robot
    from cppr_fab.checks.robot import lumen, run_robot_checks
    from cppr_fab.model.robot import resolve_robot
    from cppr_fab.model.workspace import workspace

    rr = resolve_robot(parse_robot(design))
    for s in rr.segments:
        validate_resolved(s.resolved)
    per, cross = run_robot_checks(rr)
    results = [c for res in per for c in res] + list(cross)
    row["failed"] = sorted({c.code for c in results if c.status == "fail"})
    row["warned"] = sorted({c.code for c in results if c.status == "warn"})
    row["status"] = "fail" if row["failed"] else ("warn" if row["warned"] else "pass")
    ws = workspace(rr, samples=workspace_samples)
    cov = None
    if region is not None:
        dist, _ = cKDTree(ws.tips).query(np.asarray(region.points, float))
        cov = float(np.mean(dist <= region.tolerance_mm))
    out = {**dict.fromkeys(OBJECTIVES),
           "workspace.reach_mm": float(np.hypot(ws.tips[:, 0], ws.tips[:, 1]).max()),
           "workspace.tip_angle_range_deg": float(np.degrees(2 * ws.cone_half_angle)),
           "workspace.volume_mm3.convex_hull": ws.hull_volume_mm3,
           "workspace.volume_mm3.voxel": ws.voxel_volume_mm3,
           "workspace.target_coverage": cov,
           "q_range.peak_strain": max(checks.q_range_to_json(s.resolved)["peak_strain"] for s in rr.segments),
           "tubes_stock.inner.lumen_mm": float(lumen(rr))}
    if "stiffness" in costly:
        out["stiffness.tip_N_mm"] = robot_tip_stiffness(rr, ws)
    row["objectives"] = {k: (v if v is None or math.isfinite(v) else None) for k, v in out.items()}
    return row


def robot_tip_stiffness(rr, ws) -> float:
    """The softest principal tip stiffness (N/mm) over the robot build's samples of the workspace
    ``ws`` (report.json ``stiffness.softest_N_mm.min``)."""
    from cppr_fab.checks.stiffness import robot_stiffness_summary

    return robot_stiffness_summary(rr, ws.joints)["softest_N_mm"]["min"]


def evaluate_batch(base: dict, batch: list[tuple[int, dict]], region: Region | None,
                   workspace_samples: int, costly: frozenset[str] = frozenset()) -> list[dict]:
    """:func:`evaluate` of each (index, values) pair, each row tagged with its index (one Dask task)."""
    return [{"index": i, **evaluate(base, values, region, workspace_samples, costly)} for i, values in batch]

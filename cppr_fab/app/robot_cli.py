"""The robot commands of the CLI: ``simulate --joints`` and ``ik`` (multi-segment kinematics).

JOINTS.json is a list of joint sets ``{"z0_mm": .., "segments": [{"q_mm": .., "theta_deg": ..}, …]}``
(proximal segment first); many sets come as .csv or .npy (:mod:`cppr_fab.app.joints_file`,
evaluated by :mod:`cppr_fab.app.joint_batch`). ``ik`` prints one joint set in that form, ready for ``simulate``.
Exit codes as the rest of the CLI: 0 ok, 1 target out of reach (the nearest point is printed),
2 bad input.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from cppr_fab.app.joints_file import JointsError
from cppr_fab.model.errors import DesignError, Problem

def joints_dict(z0: float, q, theta) -> dict:
    return {"z0_mm": float(z0), "segments": [{"q_mm": float(a), "theta_deg": float(math.degrees(b))}
                                             for a, b in zip(q, theta)]}


def _frame(T) -> list:
    return [[float(v) for v in row] for row in T]


def simulate_joints(rr, joints_path: Path) -> dict:
    """The ``simulate --joints`` result for a resolved robot and a JSON joints file (a .csv or .npy
    file: :func:`simulate_batch`)."""
    from cppr_fab.app.joint_batch import limits, refuse_non_finite
    from cppr_fab.model import kinematics as kin
    from cppr_fab.model import mechanics as mech
    from cppr_fab.model.robot import pairs_at

    sets = read_checked_joints(rr, joints_path)
    z0, q, th = sets.arrays()
    j = kin.joints(z0, q, th)
    try:
        pose = kin.forward(rr, j)
    except ValueError as e:
        raise JointsError(Problem(f"{sets.source}", f"the model cannot be solved: {e}")) from None
    line = kin.centreline(rr, pose)
    peaks = [mech.peak_strain(pairs_at(s, k, j.theta, j.q), st) for k, (s, st) in enumerate(zip(rr.segments, pose.states))]
    refuse_non_finite(sets, [pose.tip, pose.tips, line, *peaks, *(st.tau for st in pose.states)])
    within = limits(rr, z0, q)
    results = []
    for i in range(j.m):
        results.append({
            "joints": joints_dict(z0[i], q[i], th[i]),
            "within_limits": bool(within[i]),
            "tip_mm": [float(v) for v in pose.tip_position[i]],
            "tip_direction": [float(v) for v in pose.tip_direction[i]],
            "tip_frame": _frame(pose.tip[i]),
            "segments": [{"tip_frame": _frame(pose.tips[i, k]), "tau_N": float(pose.states[k].tau[i]),
                          "peak_strain": float(peaks[k][i])} for k in range(rr.m)],
            "centreline_mm": [[float(v) for v in p] for p in line[i]],
        })
    return {"name": rr.robot.name, "units": {"length": "mm", "force": "N", "angle": "deg"},
            "joint_limits": {"q_mm": [list(s.q_range) for s in rr.segments],
                             "z0_mm": None if rr.robot.z0_range is None else list(rr.robot.z0_range)},
            "results": results}


def is_batch(joints_path: Path) -> bool:
    """A .csv or .npy joints file: many sets, evaluated by :func:`simulate_batch`."""
    return Path(joints_path).suffix.lower() in (".csv", ".npy")


def read_checked_joints(rr, joints_path: Path):
    """The joint sets of the file, every joint within its absolute bound (:mod:`joints_file`)."""
    from cppr_fab.app.joints_file import check_bounds, read_joints

    sets = read_joints(Path(joints_path), rr.m)
    check_bounds(rr, sets)
    return sets


def simulate_batch(rr, joints_path: Path, out, as_json: bool) -> None:
    """``simulate --joints`` of a .csv or .npy file: every set evaluated, then one CSV line (or JSON
    line) per set written to the text stream ``out`` (:mod:`joint_batch`)."""
    from cppr_fab.app import joint_batch

    batch = joint_batch.evaluate(rr, read_checked_joints(rr, joints_path))
    (joint_batch.write_jsonl if as_json else joint_batch.write_csv)(batch, out)


def _vector(text: str, what: str) -> np.ndarray:
    try:
        v = np.array([float(t) for t in text.split(",")], float)
    except ValueError:
        raise DesignError(Problem(what, f"expected three comma-separated numbers, got {text!r}")) from None
    if v.shape != (3,) or not np.isfinite(v).all():
        raise DesignError(Problem(what, f"expected three finite comma-separated numbers, got {text!r}"))
    return v


def inverse(rr, tip: str, direction: str | None) -> dict:
    """The ``ik`` result: joints, residual and whether the target is reached."""
    from cppr_fab.model import inverse as ik

    target = _vector(tip, "--tip")
    d = None
    if direction is not None:
        d = _vector(direction, "--direction")
        if np.linalg.norm(d) < 1e-12:
            raise DesignError(Problem("--direction", "must not be the zero vector", direction))
    sol = ik.solve(rr, target, d)
    out = {"name": rr.robot.name, "target_mm": [float(v) for v in target],
           "joints": joints_dict(sol.z0, sol.q, sol.theta), "reachable": sol.reachable,
           "residual_mm": sol.residual_mm, "tip_mm": [float(v) for v in sol.tip],
           "tip_direction": [float(v) for v in sol.direction], "tolerance_mm": ik.TOL_MM}
    if d is not None:
        out["target_direction"] = [float(v) for v in d / np.linalg.norm(d)]
        out["direction_error_deg"] = math.degrees(sol.direction_error_rad)
    if not sol.reachable:
        out["nearest_reachable_mm"] = out["tip_mm"]
    return out


def dumps(obj) -> str:
    return json.dumps(obj, indent=2, allow_nan=False)

"""The robot commands of the CLI: ``simulate --joints`` and ``ik`` (multi-segment kinematics).

JOINTS.json is a list of joint sets ``{"z0_mm": .., "segments": [{"q_mm": .., "theta_deg": ..}, …]}``
(proximal segment first). ``ik`` prints one joint set in that form, ready for ``simulate``.
Exit codes as the rest of the CLI: 0 ok, 1 target out of reach (the nearest point is printed),
2 bad input.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

from cppr_fab.app.exits import EXIT_CHECK_FAILED, EXIT_OK
from cppr_fab.model.errors import DesignError, OptionError, Problem

_MAX_SETS = 1_000_000


def parse_joints(data, K: int, field: str = "joints") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(z0 (m,), q (m, K) mm, theta (m, K) rad) from decoded JOINTS.json; DesignError naming the entry."""
    problems = []
    if not isinstance(data, list) or not data:
        raise DesignError(Problem(field, "expected a non-empty list of joint sets"))
    if len(data) > _MAX_SETS:
        raise DesignError(Problem(field, f"at most {_MAX_SETS} joint sets", len(data)))
    z0, q, th = np.zeros(len(data)), np.zeros((len(data), K)), np.zeros((len(data), K))

    def num(v, where):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            problems.append(Problem(where, "expected a finite number", v if isinstance(v, (int, float, str)) else None))
            return 0.0
        return float(v)

    for i, js in enumerate(data):
        where = f"{field}[{i}]"
        if not isinstance(js, dict) or set(js) - {"z0_mm", "segments"} or "segments" not in js:
            problems.append(Problem(where, "expected {\"z0_mm\": mm, \"segments\": [{\"q_mm\": mm, \"theta_deg\": deg}, …]}"))
            continue
        z0[i] = num(js.get("z0_mm", 0.0), f"{where}.z0_mm")
        segs = js["segments"]
        if not isinstance(segs, list) or len(segs) != K:
            problems.append(Problem(f"{where}.segments", f"the robot has {K} segment(s): give one entry each"))
            continue
        for k, s in enumerate(segs):
            w = f"{where}.segments[{k}]"
            if not isinstance(s, dict) or set(s) - {"q_mm", "theta_deg"} or "q_mm" not in s:
                problems.append(Problem(w, "expected {\"q_mm\": mm, \"theta_deg\": deg} (theta_deg optional, 0)"))
                continue
            q[i, k] = num(s["q_mm"], f"{w}.q_mm")
            th[i, k] = math.radians(num(s.get("theta_deg", 0.0), f"{w}.theta_deg"))
    if problems:
        raise DesignError(problems[:50])
    return z0, q, th


def joints_dict(z0: float, q, theta) -> dict:
    return {"z0_mm": float(z0), "segments": [{"q_mm": float(a), "theta_deg": float(math.degrees(b))}
                                             for a, b in zip(q, theta)]}


def _frame(T, dz: float = 0.0) -> list:
    """A 4×4 frame as lists, its origin moved down by ``dz`` mm (into a frame whose origin is at z = dz)."""
    T = np.array(T, float)
    T[2, 3] -= dz
    return [[float(v) for v in row] for row in T]


def _limits(rr, z0, q) -> np.ndarray:
    """(m,) True where every joint is within its range (q: the checks' range; z0: z0_range)."""
    ok = np.ones(len(z0), bool)
    for k, s in enumerate(rr.segments):
        ok &= (q[:, k] >= s.q_range[0] - 1e-12) & (q[:, k] <= s.q_range[1] + 1e-12)
    if rr.robot.z0_range is not None:
        ok &= (z0 >= rr.robot.z0_range[0]) & (z0 <= rr.robot.z0_range[1])
    return ok


def simulate_joints(rr, joints_path: Path, frame: str = "base") -> dict:
    """The ``simulate --joints`` result for a resolved robot, positions in ``frame``
    (:mod:`cppr_fab.model.frames`)."""
    from cppr_fab.model import frames

    from cppr_fab.app.json_reader import read_json
    from cppr_fab.model import kinematics as kin
    from cppr_fab.model import mechanics as mech
    from cppr_fab.model.robot import pairs_at

    z0, q, th = parse_joints(read_json(Path(joints_path)), rr.m)
    j = kin.joints(z0, q, th)
    try:
        pose = kin.forward(rr, j)
    except ValueError as e:
        raise DesignError(Problem("joints", str(e))) from None
    line = kin.centreline(rr, pose)
    peaks = [mech.peak_strain(pairs_at(s, k, j.theta), st) for k, (s, st) in enumerate(zip(rr.segments, pose.states))]
    within = _limits(rr, z0, q)
    b1 = rr.segments[0].design.base_length
    dz = frames.origin_z(frame, b1)
    results = []
    for i in range(j.m):
        results.append({
            "joints": joints_dict(z0[i], q[i], th[i]),
            "within_limits": bool(within[i]),
            "tip_mm": [float(v) for v in frames.from_base(pose.tip_position[i], frame, b1)],
            "tip_direction": [float(v) for v in pose.tip_direction[i]],
            "tip_frame": _frame(pose.tip[i], dz),
            "segments": [{"tip_frame": _frame(pose.tips[i, k], dz), "tau_N": float(pose.states[k].tau[i]),
                          "peak_strain": float(peaks[k][i])} for k in range(rr.m)],
            "centreline_mm": [[float(v) for v in p] for p in frames.from_base(line[i], frame, b1)],
        })
    return {"name": rr.robot.name, "frame": frame, "frame_definition": frames.DESCRIPTIONS[frame],
            "units": {"length": "mm", "force": "N", "angle": "deg"},
            "joint_limits": {"q_mm": [list(s.q_range) for s in rr.segments],
                             "z0_mm": None if rr.robot.z0_range is None else list(rr.robot.z0_range)},
            "results": results}


def _vector(text: str, what: str, bound: float) -> np.ndarray:
    """Three comma-separated finite numbers, each within ±``bound``; DesignError naming ``what``."""
    try:
        v = np.array([float(t) for t in text.split(",")], float)
    except ValueError:
        raise OptionError(Problem(what, f"expected three comma-separated numbers, got {text!r}")) from None
    if v.shape != (3,) or not np.isfinite(v).all() or np.max(np.abs(v)) > bound:
        raise OptionError(Problem(what, f"expected three finite comma-separated numbers, each within ±{bound:g}, "
                                  f"got {text!r}"))
    return v


#: smallest length of a --direction (its components are bounded like --tip's)
_MIN_DIRECTION = 1e-9


def inverse(rr, tip: str, direction: str | None, tol: float | None = None, frame: str = "base") -> dict:
    """The ``ik`` result: joints, residual and whether the target is reached (within ``tol`` mm,
    default :data:`inverse.TOL_MM`); ``tip`` and the positions returned are in ``frame``."""
    from cppr_fab.model import frames
    from cppr_fab.model import inverse as ik

    tol = ik.TOL_MM if tol is None else tol
    lo, hi = ik.TOL_RANGE_MM
    if not lo <= tol <= hi:  # also refuses nan
        raise OptionError(Problem("--tol", f"must be a distance in [{lo:g}, {hi:g}] mm", tol))
    given = _vector(tip, "--tip", ik.TARGET_BOUND_MM)
    b1 = rr.segments[0].design.base_length
    target = frames.to_base(given, frame, b1)
    d = None
    if direction is not None:
        d = _vector(direction, "--direction", ik.TARGET_BOUND_MM)
        if np.linalg.norm(d) < _MIN_DIRECTION:
            raise OptionError(Problem("--direction", "must not be the zero vector (length at least "
                                      f"{_MIN_DIRECTION:g})", direction))
        d = ik.unit(d)
    sol = ik.solve(rr, target, d, tol=tol)
    tip_out = [float(v) for v in frames.from_base(sol.tip, frame, b1)]
    out = {"name": rr.robot.name, "frame": frame, "frame_definition": frames.DESCRIPTIONS[frame],
           "target_mm": [float(v) for v in given], "joints": joints_dict(sol.z0, sol.q, sol.theta),
           "reachable": sol.reachable, "residual_mm": sol.residual_mm, "tolerance_mm": tol, "tip_mm": tip_out,
           "tip_direction": [float(v) for v in sol.direction], "beyond_reach": sol.beyond_reach,
           "reach_mm": ik.atlas_of(rr).reach_mm}
    if d is not None:
        out["target_direction"] = [float(v) for v in d]
        out["direction_error_deg"] = math.degrees(sol.direction_error_rad)
    if not sol.reachable:
        out["nearest_reachable_mm"] = tip_out
    return out


def cmd_simulate_joints(args, robot) -> int:
    """``simulate --joints``: print the result (a table, or JSON with ``--json``)."""
    from cppr_fab.model.robot import resolve_robot

    out = simulate_joints(resolve_robot(robot), args.joints, args.frame)
    if args.json:
        print(dumps(out))
        return EXIT_OK
    print(f"positions in the {out['frame_definition']}")
    print(f"{'set':>4} {'tip x mm':>10} {'tip y mm':>10} {'tip z mm':>10}  tip direction            limits")
    for i, r in enumerate(out["results"]):
        x, y, z = r["tip_mm"]
        d = ", ".join(f"{v:.4f}" for v in r["tip_direction"])
        print(f"{i:>4} {x:10.4f} {y:10.4f} {z:10.4f}  [{d}]  {'ok' if r['within_limits'] else 'OUTSIDE'}")
    return EXIT_OK


def cmd_ik(args, robot) -> int:
    """``ik``: print the joints, the tip and the residual; exit 1 (and the nearest point on stderr)
    when out of reach."""
    from cppr_fab.model.robot import resolve_robot

    out = inverse(resolve_robot(robot), args.tip, args.direction, args.tol, args.frame)
    tip = ", ".join(f"{v:.6f}" for v in out["tip_mm"])
    if args.json:
        print(dumps(out))
    else:
        j = out["joints"]
        print(f"z0 = {j['z0_mm']:.6f} mm; " + "; ".join(
            f"segment {k + 1}: q = {s['q_mm']:.6f} mm, theta = {s['theta_deg']:.4f} deg"
            for k, s in enumerate(j["segments"])))
        print(f"tip = [{tip}] mm ({args.frame} frame), residual = {out['residual_mm']:.3g} mm (tolerance "
              f"{out['tolerance_mm']:g} mm)")
    if not out["reachable"]:
        why = "beyond the robot's reach" if out["beyond_reach"] else "out of reach"
        print(f"cppr-fab: target {why}; nearest reachable point [{tip}] mm ({out['residual_mm']:.6g} mm away, "
              f"{args.frame} frame)", file=sys.stderr)
        return EXIT_CHECK_FAILED
    return EXIT_OK


def dumps(obj) -> str:
    return json.dumps(obj, indent=2, allow_nan=False)

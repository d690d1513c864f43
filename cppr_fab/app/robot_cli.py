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
import sys
from pathlib import Path

import numpy as np

from cppr_fab.app.as_built_output import robot_json, robot_note, say
from cppr_fab.app.exits import EXIT_CHECK_FAILED, EXIT_OK
from cppr_fab.app.joints_file import JointsError
from cppr_fab.model.errors import OptionError, Problem


def joints_dict(z0: float, q, theta) -> dict:
    return {"z0_mm": float(z0), "segments": [{"q_mm": float(a), "theta_deg": float(math.degrees(b))}
                                             for a, b in zip(q, theta)]}


def _frame(T, dz: float = 0.0) -> list:
    """A 4×4 frame as lists, its origin moved down by ``dz`` mm (into a frame whose origin is at z = dz)."""
    T = np.array(T, float)
    T[2, 3] -= dz
    return [[float(v) for v in row] for row in T]


def simulate_joints(rr, joints_path: Path, frame: str = "base", direction: str = "out") -> dict:
    """The ``simulate --joints`` result for a resolved robot and a JSON joints file (a .csv or .npy
    file: :func:`simulate_batch`), positions in ``frame`` (:mod:`cppr_fab.model.frames`)."""
    from cppr_fab.app.joint_batch import limits, refuse_non_finite
    from cppr_fab.model import frames
    from cppr_fab.model import kinematics as kin
    from cppr_fab.model import mechanics as mech
    from cppr_fab.model.robot import pairs_at

    sets = read_checked_joints(rr, joints_path)
    z0, q, th = sets.arrays()
    j = kin.joints(z0, q, th)
    try:
        pose = kin.forward(rr, j, +1 if direction == "out" else -1)
    except ValueError as e:
        raise JointsError(Problem(f"{sets.source}", f"the model cannot be solved: {e}")) from None
    line = kin.centreline(rr, pose)
    peaks = [mech.peak_strain(_pairs(s, pairs_at(s, k, j.theta, j.q)), st)
             for k, (s, st) in enumerate(zip(rr.segments, pose.states))]
    refuse_non_finite(sets, [pose.tip, pose.tips, line, *peaks, *(st.tau for st in pose.states)])
    within = limits(rr, z0, q)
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
            **robot_json([s.design for s in rr.segments], direction),
            "units": {"length": "mm", "force": "N", "angle": "deg"},
            "joint_limits": {"q_mm": [list(s.q_range) for s in rr.segments],
                             "z0_mm": None if rr.robot.z0_range is None else list(rr.robot.z0_range)},
            "results": results}


def _pairs(seg, p):
    """A segment's pairs as built (its calibration block) from its coupled pairs ``p``."""
    if seg.as_built is None:
        return p
    from cppr_fab.model.as_built import pairs

    return pairs(seg.design, seg.as_built, p)


def is_batch(joints_path: Path) -> bool:
    """A .csv or .npy joints file: many sets, evaluated by :func:`simulate_batch`."""
    return Path(joints_path).suffix.lower() in (".csv", ".npy")


def read_checked_joints(rr, joints_path: Path):
    """The joint sets of the file, every joint within its absolute bound (:mod:`joints_file`)."""
    from cppr_fab.app.joints_file import check_bounds, read_joints

    sets = read_joints(Path(joints_path), rr.m)
    check_bounds(rr, sets)
    return sets


def simulate_batch(rr, joints_path: Path, out, as_json: bool, frame: str = "base") -> None:
    """``simulate --joints`` of a .csv or .npy file: every set evaluated, then one CSV line (or JSON
    line) per set written to the text stream ``out`` (:mod:`joint_batch`), positions in ``frame``."""
    import dataclasses

    from cppr_fab.app import joint_batch
    from cppr_fab.model import frames

    batch = joint_batch.evaluate(rr, read_checked_joints(rr, joints_path))
    if frame != "base":
        batch = dataclasses.replace(batch, tip=frames.from_base(batch.tip, frame, rr.segments[0].design.base_length))
    (joint_batch.write_jsonl if as_json else joint_batch.write_csv)(batch, out)


def _vector(text: str, what: str, bound: float) -> np.ndarray:
    """Three comma-separated finite numbers, each within ±``bound``; OptionError naming ``what``."""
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
           "reach_mm": ik.atlas_of(rr).reach_mm, **robot_json([s.design for s in rr.segments], "out")}
    if d is not None:
        out["target_direction"] = [float(v) for v in d]
        out["direction_error_deg"] = math.degrees(sol.direction_error_rad)
    if not sol.reachable:
        out["nearest_reachable_mm"] = tip_out
    return out


def cmd_simulate_joints(args, robot) -> int:
    """``simulate --joints``: print the result (a table, or JSON with ``--json``; a .csv or .npy
    file streams one line per set, :func:`simulate_batch`)."""
    from cppr_fab.model.robot import resolve_robot

    rr = resolve_robot(robot)
    if is_batch(args.joints):  # many sets: a CSV (or JSON-lines) stream, one line per set
        simulate_batch(rr, args.joints, sys.stdout, args.json, args.frame)
        return EXIT_OK
    out = simulate_joints(rr, args.joints, args.frame, args.direction)
    if args.json:
        print(dumps(out))
        return EXIT_OK
    print(f"positions in the {out['frame_definition']}")
    say(robot_note([s.design for s in rr.segments], f"moving {args.direction}"), False)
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

    rr = resolve_robot(robot)
    out = inverse(rr, args.tip, args.direction, args.tol, args.frame)
    say(robot_note([s.design for s in rr.segments], "moving out"), args.json)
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

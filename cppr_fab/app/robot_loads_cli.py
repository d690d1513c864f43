"""``simulate --joints ... --load/--gravity`` and ``ik ... --load/--gravity``: robots under load.

The loaded statics of :mod:`cppr_fab.model.robot_loads` at every joint set of a JSON joints file,
and the loaded inverse kinematics of :mod:`cppr_fab.model.loaded_inverse`. Options and their bounds
as the single segment's (:mod:`cppr_fab.app.load_cases`, docs/loads.md): an arc length S is along the
unactuated robot from its base, 0 ≤ S ≤ the last segment's length. Bad input exits 2 naming the
option, nothing is written (these commands write no files); no static state under the load, a limit
reached or a target missed exits 1. Positions in the named --frame (default the robot base frame).
"""

from __future__ import annotations

import json
import math
import sys

from cppr_fab.app.exits import EXIT_BAD_INPUT, EXIT_CHECK_FAILED, EXIT_OK
from cppr_fab.app.load_cases import BadOption, int_option, numbers, parse_load, robot_gravity


def _bad(message: str) -> int:
    print(f"cppr-fab: {message}", file=sys.stderr)
    return EXIT_BAD_INPUT


def _case(args, rr):
    """(LoadCase, k, actuator stiffness) of the options; BadOption naming the option."""
    from cppr_fab.model import loads as ld
    from cppr_fab.model import statics as stx

    if getattr(args, "shape", False):
        raise BadOption("--shape: the tracking points are not given under load yet (drop --shape or --load)")
    k = int_option(args.elements, "--elements", 1, 64, stx.DEFAULT_K)
    ka = None
    if args.actuator_stiffness is not None:
        try:
            ka = float(args.actuator_stiffness)
        except ValueError:
            ka = math.nan
        if not (math.isfinite(ka) and 1e-6 <= ka <= 1e12):
            raise BadOption(f"--actuator-stiffness: expected N/mm within [1e-06, 1e+12], got {args.actuator_stiffness!r}")
    length = rr.segments[-1].design.outer_length
    points = tuple(parse_load(s, length) for s in (args.load or ()))
    g = robot_gravity(rr, args.gravity)
    return ld.LoadCase(points=points, gravity=g), k, ka


def _joints(z0, q, theta) -> dict:
    return {"z0_mm": float(z0), "segments": [{"q_mm": float(a), "theta_deg": math.degrees(float(b))}
                                             for a, b in zip(q, theta)]}


def _result(rr, r, frame: str) -> dict:
    """One loaded joint set as JSON (positions in ``frame``, the reaction's moment about its origin)."""
    from types import SimpleNamespace

    import numpy as np

    from cppr_fab.checks import load_capacity as lc
    from cppr_fab.model import frames

    b1 = rr.segments[0].design.base_length
    o = np.array([0.0, 0.0, frames.origin_z(frame, b1)])
    segs = []
    for i, (seg, st, ch) in enumerate(zip(rr.segments, r.states, r.setup.chains)):
        ratio = lc.ratios(seg.design, ch, SimpleNamespace(state=st, strain=r.strain[i]))
        segs.append({"tau_N": float(r.tau[i]), "tau_unloaded_N": float(ch.tau0), "twist_rad": float(r.twist[i]),
                     "notch_peak_strain": r.strain[i].tolist(), "peak_strain": float(r.strain[i].max()),
                     "strain_ok": bool(r.strain[i].max() <= seg.design.strain_design), "limit_ratios": ratio})
    F, M = r.reaction[:3], r.reaction[3:]
    return {"equilibrium": True, "tip_mm": frames.from_base(r.tip, frame, b1).tolist(),
            "tip_direction": r.direction.tolist(),
            "unloaded_tip_mm": frames.from_base(r.unloaded_tip, frame, b1).tolist(),
            "deflection_mm": r.deflection.tolist(), "deflection_norm_mm": float(np.linalg.norm(r.deflection)),
            "tip_rotation_rad": r.rotation.tolist(), "segments": segs,
            "base_reaction": {"force_N": F.tolist(), "moment_Nmm": (M - np.cross(o, F)).tolist()}}


def _header(frame: str, k: int, case) -> dict:
    from cppr_fab.model import frames

    return {"frame": frame, "frame_definition": frames.DESCRIPTIONS[frame], "elements_per_notch": k,
            "units": {"length": "mm", "force": "N", "moment": "N·mm", "angle": "rad (theta_deg: deg)"},
            "loads": [{"s_mm": p.s, "force_N": list(p.force), "moment_Nmm": list(p.moment)} for p in case.points],
            "gravity_m_s2": None if case.gravity is None else list(case.gravity)}


def simulate(args, robot) -> int:
    """``simulate --joints FILE --load/--gravity``: the loaded robot at every joint set."""
    from pathlib import Path

    from cppr_fab.app.joints_file import check_bounds, read_joints
    from cppr_fab.model import robot_loads as rl
    from cppr_fab.model import robot_response as rresp
    from cppr_fab.model import statics as stx
    from cppr_fab.model.robot import resolve_robot

    rr = resolve_robot(robot)
    try:
        if Path(args.joints).suffix.lower() in (".csv", ".npy"):
            raise BadOption("--joints: under --load/--gravity give a JSON joints file (a .csv or .npy batch "
                            "is evaluated unloaded only)")
        case, k, ka = _case(args, rr)
    except BadOption as e:
        return _bad(str(e))
    sets = read_joints(Path(args.joints), rr.m)
    check_bounds(rr, sets)
    z0, q, th = sets.arrays()
    setups = []
    for i in range(z0.size):
        try:
            setups.append(rl.setup(rr, float(z0[i]), q[i], th[i], k=k, actuator_stiffness=ka))
        except ValueError as e:
            return _bad(f"--joints: joint set {i}: {e}")
    rows, failed = [], []
    for i, su in enumerate(setups):
        head = {"joints": _joints(z0[i], q[i], th[i])}
        try:
            r = rresp.respond(su, case)
        except stx.EquilibriumLost as e:
            failed.append(f"joint set {i}: no static state beyond {100 * e.fraction:.3g} % of the load (equilibrium)")
            rows.append({**head, "equilibrium": False, "converged_share_of_load": e.fraction})
            continue
        except ValueError as e:
            return _bad(f"--load/--gravity: {e}")
        row = {**head, **_result(rr, r, args.frame)}
        for s, seg in enumerate(row["segments"]):
            failed += [f"joint set {i}, segment {s + 1}: {name} reached ({seg['limit_ratios'][name]:.3g} of its limit)"
                       for name in ("strain_max", "buckling", "closure") if seg["limit_ratios"][name] >= 1.0]
        rows.append(row)
    out = {"name": rr.robot.name, **_header(args.frame, k, case), "results": rows}
    if args.json:
        print(json.dumps(out, indent=2, allow_nan=False))
    else:
        _print(out)
    for f in failed:
        print(f"cppr-fab: FAIL {f}", file=sys.stderr)
    return EXIT_CHECK_FAILED if failed else EXIT_OK


def _print(out) -> None:
    print(f"positions in the {out['frame_definition']}")
    for i, r in enumerate(out["results"]):
        if not r["equilibrium"]:
            print(f"set {i}: no static equilibrium (converged to {100 * r['converged_share_of_load']:.3g} % of the load)")
            continue
        t, d = r["tip_mm"], r["deflection_mm"]
        print(f"set {i}: loaded tip [{', '.join(f'{v:.4f}' for v in t)}] mm, direction "
              f"[{', '.join(f'{v:.4f}' for v in r['tip_direction'])}], deflection [{', '.join(f'{v:.4f}' for v in d)}] "
              f"mm (|{r['deflection_norm_mm']:.4f}|)")
        for s, seg in enumerate(r["segments"]):
            flag = "" if seg["strain_ok"] else "  > eps_FS"
            print(f"  segment {s + 1}: tau {seg['tau_N']:.4f} N (unloaded {seg['tau_unloaded_N']:.4f}), twist "
                  f"{seg['twist_rad']:.4g} rad, peak strain {seg['peak_strain']:.6f}{flag}")
        f, m = r["base_reaction"]["force_N"], r["base_reaction"]["moment_Nmm"]
        print(f"  base reaction F = [{', '.join(f'{v:.4g}' for v in f)}] N, M = [{', '.join(f'{v:.4g}' for v in m)}] N·mm")


def ik(args, robot) -> int:
    """``ik --load/--gravity``: the joints that put the loaded tip on --tip (exit 1 when missed)."""
    import numpy as np

    from cppr_fab.model import frames
    from cppr_fab.model import inverse as inv
    from cppr_fab.model import loaded_inverse as li
    from cppr_fab.model import statics as stx
    from cppr_fab.model.robot import resolve_robot

    rr = resolve_robot(robot)
    tol = inv.TOL_MM if args.tol is None else args.tol
    try:
        if not inv.TOL_RANGE_MM[0] <= tol <= inv.TOL_RANGE_MM[1]:
            raise BadOption(f"--tol: must be a distance in [{inv.TOL_RANGE_MM[0]:g}, {inv.TOL_RANGE_MM[1]:g}] mm, "
                            f"got {tol}")
        given = np.array(numbers(args.tip, "--tip", (3,)))
        d = None
        if args.direction is not None:
            d = np.array(numbers(args.direction, "--direction", (3,)))
        for name, v in (("--tip", given), ("--direction", d)):
            if v is not None and np.max(np.abs(v)) > inv.TARGET_BOUND_MM:
                raise BadOption(f"{name}: each component within ±{inv.TARGET_BOUND_MM:g}")
        if d is not None:
            if np.linalg.norm(d) < 1e-9:
                raise BadOption("--direction: must not be the zero vector (length at least 1e-09)")
            d = inv.unit(d)
        case, k, ka = _case(args, rr)
    except BadOption as e:
        return _bad(str(e))
    b1 = rr.segments[0].design.base_length
    target = frames.to_base(given, args.frame, b1)
    try:
        s = li.solve(rr, target, case, d, tol=tol, k=k, actuator_stiffness=ka)
    except stx.EquilibriumLost as e:
        print(f"cppr-fab: FAIL no static state beyond {100 * e.fraction:.3g} % of the load at the unloaded answer "
              "(equilibrium)", file=sys.stderr)
        return EXIT_CHECK_FAILED
    except ValueError as e:
        return _bad(f"--load/--gravity: {e}")
    sol, un = s.solution, s.unloaded
    tip = frames.from_base(sol.tip, args.frame, b1).tolist()
    out = {"name": rr.robot.name, **_header(args.frame, k, case), "target_mm": given.tolist(),
           "joints": _joints(sol.z0, sol.q, sol.theta), "reachable": sol.reachable, "residual_mm": sol.residual_mm,
           "tolerance_mm": tol, "tip_mm": tip, "tip_direction": sol.direction.tolist(),
           "deflection_mm": s.response.deflection.tolist(), "loaded_solves": s.loaded_solves,
           "unloaded_answer": {"joints": _joints(un.z0, un.q, un.theta), "residual_mm": un.residual_mm}}
    if d is not None:
        out["target_direction"] = d.tolist()
        out["direction_error_deg"] = math.degrees(sol.direction_error_rad)
    if args.json:
        print(json.dumps(out, indent=2, allow_nan=False))
    else:
        j = out["joints"]
        print(f"z0 = {j['z0_mm']:.6f} mm; " + "; ".join(
            f"segment {i + 1}: q = {g['q_mm']:.6f} mm, theta = {g['theta_deg']:.4f} deg"
            for i, g in enumerate(j["segments"])))
        print(f"loaded tip = [{', '.join(f'{v:.6f}' for v in tip)}] mm ({args.frame} frame), residual = "
              f"{sol.residual_mm:.3g} mm (tolerance {tol:g} mm); deflection under the load "
              f"{float(np.linalg.norm(s.response.deflection)):.4g} mm")
    if not sol.reachable:
        print(f"cppr-fab: the loaded tip misses the target; nearest [{', '.join(f'{v:.6f}' for v in tip)}] mm "
              f"({sol.residual_mm:.6g} mm away, {args.frame} frame)", file=sys.stderr)
        return EXIT_CHECK_FAILED
    return EXIT_OK

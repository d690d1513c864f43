"""``simulate --load/--gravity`` and ``stiffness``: the segment under load on the command line.

Only the standard library at import (cli.py's rule: ``--help`` stays instant). Bounds of every
option (docs/loads.md): forces |F_i| ≤ 1e4 N, moments |M_i| ≤ 1e6 N·mm, arc length
0 ≤ s ≤ S (the outer tube's length, from the robot base), gravity |g| ≤ 1000 m/s², elements per notch
1 … 64, actuator stiffness 1e-6 … 1e12 N/mm. Bad input exits 2 naming the option and the range, and
nothing is written (these commands write no files). Positions are in the robot's base frame:
origin at the proximal end of the outer tube, z along its axis, x–z the bending plane.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from cppr_fab.app.exits import EXIT_BAD_INPUT, EXIT_CHECK_FAILED, EXIT_OK
from cppr_fab.app.load_cases import BadOption, int_option as _int_option, parse_gravity, parse_load, robot_gravity

FRAME = "base: origin at the outer tube's proximal end, z along the tube axis, x-z the bending plane"


def add_load_options(p) -> None:
    """--load, --gravity, --elements and --actuator-stiffness on ``simulate``."""
    p.add_argument("--load", action="append", metavar="SPEC",
                   help="a load on the robot, base frame, repeatable: tip:FX,FY,FZ[,MX,MY,MZ] (N, N·mm) at the "
                   "tip, or at:S:FX,FY,FZ[,MX,MY,MZ] at arc length S mm from the robot base")
    p.add_argument("--gravity", metavar="GX,GY,GZ", help="gravity in m/s², base frame (e.g. 0,0,-9.81 with "
                   "the robot pointing up); needs the tubes' density_g_cm3")
    _common(p)


def _common(p) -> None:
    p.add_argument("--elements", type=str, default=None, help="constant-curvature elements per notch "
                   "(1-64, default 4)")
    p.add_argument("--actuator-stiffness", type=str, default=None, metavar="N_PER_MM",
                   help="axial stiffness of the actuator holding q, N/mm (default: rigid)")


def add_stiffness_parser(sub) -> None:
    s = sub.add_parser("stiffness", help="tip compliance, principal stiffnesses and load capacity",
                       description="At actuation --q (default 0): the 6x6 tip compliance (translations mm/N, "
                       "rotations rad/(N·mm)), the principal translational stiffnesses (N/mm) and their "
                       "directions, and the load capacity along ±x, ±y, ±z of the tip frame (first of: strain "
                       "at ε_FS (warn) / ε_max, Euler buckling of a notch, notch closure, buckling of the pair, "
                       "loss of equilibrium).")
    s.add_argument("design", type=Path, help="design file (one segment)")
    s.add_argument("--q", default="0", help="one segment: actuation in mm (default 0)")
    s.add_argument("--joints", type=Path, help="robots: JOINTS.json as for simulate --joints; "
                   "the compliance, principal stiffnesses and capacity at every joint set")
    s.add_argument("--gravity", metavar="GX,GY,GZ", help="gravity applied with every capacity load, m/s²")
    s.add_argument("--no-capacity", action="store_true", help="robots (--joints): the compliance and principal "
                   "stiffnesses alone (the capacity takes a nonlinear search per joint set)")
    s.add_argument("--json", action="store_true", help="machine-readable output")
    _common(s)


# --------------------------------------------------------------------------- parsing


def _stiffness_option(text):
    if text is None:
        return None
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not (math.isfinite(v) and 1e-6 <= v <= 1e12):
        raise BadOption(f"--actuator-stiffness: expected N/mm within [1e-06, 1e+12], got {text!r}")
    return v


def _qs(text: str, limit: float) -> list[float]:
    try:
        qs = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise BadOption(f"--q: expected comma-separated numbers in mm, got {text!r}") from None
    if not qs or not all(math.isfinite(q) and abs(q) <= limit for q in qs):
        raise BadOption(f"--q: expected finite actuations in mm within [-{limit:g}, {limit:g}], got {text!r}")
    return qs


def _setup(args, design):
    """(qs, k, actuator stiffness, gravity) of the options, BadOption when out of range."""
    from cppr_fab.app.design_file import schema
    from cppr_fab.model import statics as stx

    limit = schema()["properties"]["actuation"]["properties"]["q_max"]["maximum"]
    qs = _qs(args.q, limit)
    k = _int_option(args.elements, "--elements", 1, 64, stx.DEFAULT_K)
    return qs, k, _stiffness_option(args.actuator_stiffness), parse_gravity(args.gravity)


def _chain(design, q, k, ka):
    from cppr_fab.model import statics as stx

    try:
        return stx.chain(design, q, k=k, actuator_stiffness=ka)
    except ValueError as e:
        raise BadOption(f"--q: {e}") from None


def _bad(message: str) -> int:
    print(f"cppr-fab: {message}", file=sys.stderr)
    return EXIT_BAD_INPUT


def _fail_check(message: str) -> int:
    print(f"cppr-fab: FAIL {message}", file=sys.stderr)
    return EXIT_CHECK_FAILED


# --------------------------------------------------------------------------- simulate under load


def simulate(args, design) -> int:
    """``simulate --q ... --load/--gravity``: the loaded pose per q (module docstring)."""
    from cppr_fab.checks import load_capacity as lc
    from cppr_fab.model import loads as ld
    from cppr_fab.model import response as rsp
    from cppr_fab.model import statics as stx

    try:
        if getattr(args, "shape", False):
            raise BadOption("--shape: the tracking points are not given under load yet (drop --shape or --load)")
        qs, k, ka, g = _setup(args, design)
        S = design.outer_length
        points = tuple(parse_load(s, S) for s in (args.load or ()))
        if g is not None and any(g):
            for tube in (design.outer, design.inner):
                ld.density(tube.material, "outer" if tube is design.outer else "inner")
        case = ld.LoadCase(points=points, gravity=g)
        chains = [_chain(design, q, k, ka) for q in qs]
    except BadOption as e:
        return _bad(str(e))
    except ValueError as e:  # gravity without density
        return _bad(f"--gravity: {e}")
    rows, failed = [], []
    for q, ch in zip(qs, chains):
        try:
            r = rsp.respond(design, ch, case)
        except stx.EquilibriumLost as e:
            failed.append(f"q = {q:g} mm: no static equilibrium beyond {100 * e.fraction:.3g} % of the load "
                          "(equilibrium)")
            rows.append({"q_mm": q, "equilibrium": False, "converged_share_of_load": e.fraction})
            continue
        ratio = lc.ratios(design, ch, r)
        over = [name for name in ("strain_max", "buckling", "closure") if ratio[name] >= 1.0]
        failed += [f"q = {q:g} mm: {name} reached ({ratio[name]:.3g} of its limit)" for name in over]
        rows.append(_row(q, r, ratio, design))
    out = {"name": design.name, "frame": FRAME, "elements_per_notch": k, "strain_design": design.strain_design,
           "loads": [{"s_mm": p.s, "force_N": list(p.force), "moment_Nmm": list(p.moment)} for p in points],
           "gravity_m_s2": None if g is None else list(g), "results": rows}
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        _print_simulate(rows)
    if failed:
        for f in failed:
            print(f"cppr-fab: FAIL {f}", file=sys.stderr)
        return EXIT_CHECK_FAILED
    return EXIT_OK


def _row(q, r, ratio, design) -> dict:
    import numpy as np

    return {"q_mm": q, "equilibrium": True, "tip_mm": r.tip.tolist(), "tip_direction": r.direction.tolist(),
            "deflection_mm": r.deflection.tolist(), "deflection_norm_mm": float(np.linalg.norm(r.deflection)),
            "tip_rotation_rad": r.rotation.tolist(), "tau_N": r.tau, "tau_unloaded_N": r.unloaded.tau,
            "notch_peak_strain": r.strain.tolist(), "peak_strain": float(r.strain.max()),
            "strain_ok": bool(r.strain.max() <= design.strain_design), "notch_twist_rad": r.twist.tolist(),
            "base_reaction": {"force_N": r.reaction[:3].tolist(), "moment_Nmm": r.reaction[3:].tolist()},
            "limit_ratios": ratio}


def _print_simulate(rows) -> None:
    print(f"{'q mm':>8} {'tip x':>9} {'tip y':>9} {'tip z':>9} {'|defl| mm':>10} {'tau N':>9} {'peak strain':>12}")
    for r in rows:
        if not r["equilibrium"]:
            print(f"{r['q_mm']:8.4f}  no static equilibrium (converged to {100 * r['converged_share_of_load']:.3g} % "
                  "of the load)")
            continue
        x, y, z = r["tip_mm"]
        flag = "" if r["strain_ok"] else "  > eps_FS"
        print(f"{r['q_mm']:8.4f} {x:9.4f} {y:9.4f} {z:9.4f} {r['deflection_norm_mm']:10.4f} {r['tau_N']:9.4f} "
              f"{r['peak_strain']:12.6f}{flag}")
        f, m = r["base_reaction"]["force_N"], r["base_reaction"]["moment_Nmm"]
        print(f"{'':8} base reaction F = [{', '.join(f'{v:.4g}' for v in f)}] N, "
              f"M = [{', '.join(f'{v:.4g}' for v in m)}] N·mm")


# --------------------------------------------------------------------------- stiffness


def stiffness_command(args, load_robot) -> int:
    """``stiffness``: one segment at --q (:func:`stiffness`), or a robot at every set of --joints."""
    from cppr_fab.model.design import resolve

    robot = load_robot(args.design)
    if args.joints is not None:
        return robot_stiffness(args, robot)
    if robot.m > 1:
        return _bad(f"--joints: the file has {robot.m} segments; give their joint sets with --joints FILE")
    if args.no_capacity:
        return _bad("--no-capacity: only with --joints (a single segment's capacity is fast)")
    return stiffness(args, resolve(robot.segments[0].design).design)


def robot_stiffness(args, robot) -> int:
    """The robot's tip compliance (:func:`robot_statics.robot_compliance`) and its load capacity along
    the tip frame (:func:`checks.robot_capacity.tip_frame_capacities`, --gravity a preload) at every
    joint set."""
    from cppr_fab.app.joints_file import check_bounds, read_joints
    from cppr_fab.checks import robot_capacity as rc
    from cppr_fab.model import compliance as cp
    from cppr_fab.model import loads as ld
    from cppr_fab.model import robot_loads as rl
    from cppr_fab.model import robot_statics as rs
    from cppr_fab.model import statics as stx
    from cppr_fab.model.robot import resolve_robot

    rr = resolve_robot(robot)
    try:
        k = _int_option(args.elements, "--elements", 1, 64, stx.DEFAULT_K)
        if args.actuator_stiffness is not None:
            raise BadOption("--actuator-stiffness: not modelled for robots (--joints) yet")
        if args.no_capacity and args.gravity is not None:
            raise BadOption("--gravity: a preload of the capacity; it has no effect with --no-capacity")
        g = robot_gravity(rr, args.gravity)
    except BadOption as e:
        return _bad(str(e))
    base = ld.LoadCase(gravity=g)
    sets = read_joints(args.joints, rr.m)  # JSON, CSV or .npy, each joint within its bound, named
    check_bounds(rr, sets)
    z0, q, th = sets.arrays()
    results = []
    for i in range(z0.size):
        try:
            C = rs.robot_compliance(rr, float(z0[i]), q[i], th[i], k=k)
            su = rl.setup(rr, float(z0[i]), q[i], th[i], k=k)
        except ValueError as e:
            return _bad(f"--joints: joint set {i}: {e}")
        K = cp.principal(C)
        row = {"z0_mm": float(z0[i]), "q_mm": q[i].tolist(), "theta_rad": th[i].tolist(),
               "compliance": C.tolist(), "principal_stiffness_N_mm": K.k_principal.tolist(),
               "principal_directions": K.directions.T.tolist()}
        if not args.no_capacity:
            try:
                row["capacity"] = rc.tip_frame_capacities(su, base)
            except stx.EquilibriumLost:
                return _fail_check(f"joint set {i}: no static equilibrium under gravity alone")
        results.append(row)
    out = {"name": robot.name, "frame": FRAME, "elements_per_notch": k,
           "gravity_m_s2": None if g is None else list(g), "capacity_rtol": rc.RTOL,
           "compliance_order": ["x", "y", "z", "rx", "ry", "rz"], "results": results}
    if args.json:
        print(json.dumps(out, indent=2, allow_nan=False))
        return EXIT_OK
    for i, r in enumerate(results):
        print(f"joint set {i}: principal stiffness " + ", ".join(f"{v:.4g}" for v in r["principal_stiffness_N_mm"])
              + " N/mm; torsional compliance about z " + f"{r['compliance'][5][5]:.4g} rad/(N·mm)")
        if "capacity" in r:
            _print_capacity(r["capacity"])
    return EXIT_OK


def _print_capacity(caps) -> None:
    print("capacity along the tip frame's axes (N): warn at ε_FS / first failure (— : not before it)")
    for c in caps:
        w = ("beyond" if c["governing"] is None else "—") if c["warn_N"] is None else f"{c['warn_N']:.4g}"
        f = "beyond" if c["fail_N"] is None else f"{c['fail_N']:.4g} ({c['governing']})"
        print(f"  {c['direction']:>3}: {w:>10} / {f}")


def stiffness(args, design) -> int:
    """``stiffness DESIGN [--q Q]``: compliance, principal stiffnesses, capacities."""
    from cppr_fab.checks import load_capacity as lc
    from cppr_fab.model import compliance as cp
    from cppr_fab.model import loads as ld
    from cppr_fab.model import statics as stx

    try:
        qs, k, ka, g = _setup(args, design)
        if len(qs) != 1:
            raise BadOption(f"--q: stiffness takes one actuation, got {len(qs)}")
        if g is not None and any(g):
            for tube in (design.outer, design.inner):
                ld.density(tube.material, "outer" if tube is design.outer else "inner")
        ch = _chain(design, qs[0], k, ka)
    except BadOption as e:
        return _bad(str(e))
    except ValueError as e:
        return _bad(f"--gravity: {e}")
    base = ld.LoadCase(gravity=g)
    try:
        st = stx.solve(ch, base)
    except stx.EquilibriumLost:
        return _fail_check("no static equilibrium under gravity alone")
    K = cp.compliance(st, design, base)
    caps = lc.tip_frame_capacities(design, ch, base)[0]
    out = {"name": design.name, "q_mm": qs[0], "frame": FRAME, "elements_per_notch": k,
           "compliance": {"order": ["x", "y", "z", "rx", "ry", "rz"], "against": ["Fx", "Fy", "Fz", "Mx", "My", "Mz"],
                          "units": "translation rows mm/N and mm/(N·mm); rotation rows rad/N and rad/(N·mm)",
                          "matrix": K.C.tolist()},
           "principal_stiffness_N_mm": K.k_principal.tolist(), "principal_directions": K.directions.T.tolist(),
           "capacity": caps}
    if args.json:
        print(json.dumps(out, indent=2))
        return EXIT_OK
    print(f"{design.name} at q = {qs[0]:g} mm (base frame; {k} elements per notch)")
    print("tip compliance (rows x y z rx ry rz; columns Fx Fy Fz Mx My Mz):")
    for row in K.C:
        print("  " + " ".join(f"{v:11.4g}" for v in row))
    for kv, d in zip(K.k_principal, K.directions.T):
        print(f"principal stiffness {kv:10.4g} N/mm along [{', '.join(f'{v:.4f}' for v in d)}]")
    _print_capacity(caps)
    return EXIT_OK

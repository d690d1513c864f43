"""The ``cppr-fab`` command line.

Only the standard library is imported at start-up so that ``--help`` and ``--version`` are
instant; each command imports what it needs.

Exit codes: see :mod:`cppr_fab.app.exits`.
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import json
import os
import sys
from pathlib import Path

from cppr_fab import __version__
from cppr_fab.app import loads_cli
from cppr_fab.app.cli_common import Progress as _Progress
from cppr_fab.app.cli_common import fail as _fail
from cppr_fab.app.cli_common import load as _load
from cppr_fab.app.cli_common import load_robot_file as _load_robot
from cppr_fab.app import as_built_output
from cppr_fab.app.calibrate_cli import add_calibrate_parser, cmd_calibrate
from cppr_fab.app.fea_cli import add_build_options, add_fea_parser, build_request, cmd_fea
from cppr_fab.app.exits import EXIT_BAD_INPUT, EXIT_CHECK_FAILED, EXIT_OK, outcome
from cppr_fab.app.exits import snapshot as _snapshot
from cppr_fab.app.explore_cli import add_explore_parser, cmd_explore
from cppr_fab.app.design_cli import add_design_parser, cmd_design


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="cppr-fab",
        description="Design, simulate and build fabrication files for concentric push-pull robots.",
    )
    ap.add_argument("--version", action="version", version=f"cppr-fab {__version__}")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND", required=True)

    b = sub.add_parser("build", help="write meshes, print/laser files and the report for a design",
                       description="Design (if given a target), validate, and write DIR/<name>/: outer.stl, "
                       "inner.stl, assembly.3mf, design.resolved.json, report.json, report.md and figures; "
                       "laser designs also get <tube>.dxf and <tube>.nc.")
    b.add_argument("design", type=Path, help="design file (notch table or target)")
    b.add_argument("-o", "--out", type=Path, default=Path("out"), help="output folder (default: out/)")
    b.add_argument("-q", "--quiet", action="store_true", help="print nothing but the failed checks and the "
                   "output folder (no progress, warnings or summary)")
    b.add_argument("--no-figures", action="store_true", help="skip the report's PNG figures (faster, for batch "
                   "sweeps); report.md says they were skipped")
    b.add_argument("--r12", action="store_true", help="laser designs: also write <tube>.r12.dxf (plain polylines, "
                   "no bulges) for older laser software")
    st = b.add_mutually_exclusive_group()
    st.add_argument("--step", action="store_true", default=None, help="insist on the exact STEP solids (outer.step, "
                    "inner.step, assembly.step; written by default when the extra 'step' is installed): exit 2 without it")
    st.add_argument("--no-step", dest="step", action="store_false", help="skip the STEP solids (faster)")
    add_build_options(b)

    add_design_parser(sub)

    s = sub.add_parser("simulate", help="forward kinematics at given actuations",
                       description="Tip position, tip angle, tension and peak strain (%) for each actuation q (mm; "
                       "q > 0 pulls the inner tube); q outside the checked actuation range is flagged, and a laser-cut "
                       "flat table also gets the made part's strain (radial walls, C609), which strain_ok judges. "
                       "Write negative values as --q=-4,4.")
    s.add_argument("design", type=Path, help="design file (a target is designed first)")
    how = s.add_mutually_exclusive_group(required=True)
    how.add_argument("--q", help="one segment: comma-separated actuations in mm, e.g. --q=-4,0,4")
    how.add_argument("--joints", type=Path, help="JOINTS.json: a list of {\"z0_mm\": mm, \"segments\": "
                     "[{\"q_mm\": mm, \"theta_deg\": deg}, ...]} (proximal segment first); spatial results. "
                     "Many sets: a .csv (columns z0_mm,q1_mm,theta1_deg,q2_mm,...) or .npy file, answered by one "
                     "CSV line per set (JSON lines with --json); see docs/inputs.md")
    s.add_argument("--json", action="store_true", help="machine-readable output")
    s.add_argument("--shape", action="store_true", help="the tracking points too: every notch base and the tip "
                   "per q (x, z, heading); as CSV q_mm,notch,x_mm,z_mm,angle_deg, or in the JSON with --json")
    loads_cli.add_load_options(s)
    s.add_argument("--direction", choices=("out", "back"), default="out", help="with a calibration block's friction: "
                   "moving outward (|q| growing, Pass 1, default) or coming back (Pass 2)")
    s.add_argument("--figure", type=Path, metavar="PNG", help="with --q: draw the shapes at each q moving out and "
                   "back (the hysteresis band of a calibration block's friction) into this PNG file")
    _frame_option(s, "the positions printed")

    cm = sub.add_parser("compare", help="measured notch-base positions against the model (RMS shape error)",
                       description="Read measured tracking points (CSV q_mm,notch,x_mm,z_mm[,angle_deg], in the "
                       "frame of 'simulate --shape' and tracking.csv: the base frame unless --frame notch1), and give "
                       "per q the paper's RMS shape error (Sec. IV-C: RMS notch-base position error over the notches, "
                       "divided by the robot length); "
                       "write DIR/<name>_compare/compare.json and fig_compare.png.")
    cm.add_argument("design", type=Path, help="design file (a target is designed first)")
    cm.add_argument("measured", type=Path, help="CSV of measured points")
    cm.add_argument("-o", "--out", type=Path, default=Path("out"), help="output folder (default: out/)")
    cm.add_argument("--json", action="store_true", help="print compare.json instead of the table")
    _frame_option(cm, "the measured CSV's x_mm, z_mm")

    k = sub.add_parser("ik", help="inverse kinematics: joints that reach a tip position",
                       description="Joints within their limits (q over the checks' range, theta over a full turn, "
                       "z0 over actuation.z0_range) that put the robot tip at --tip (and its axis along --direction). "
                       "Exit 1 when the target is out of reach (the nearest reachable point is printed). The residual "
                       "|tip - target| is always printed.")
    k.add_argument("design", type=Path, help="design file (one or several segments)")
    k.add_argument("--tip", required=True, help="target tip position x,y,z in mm (in --frame; each |coordinate| "
                   "at most 1e6 mm)")
    k.add_argument("--direction", help="target tip direction dx,dy,dz: finite, not zero (each |component| at most "
                   "1e6), normalised")
    k.add_argument("--tol", type=float, default=1e-3, help="distance that counts as reached, mm, in [1e-9, 1] "
                   "(default 1e-3; with --direction also the direction error times the robot length)")
    _frame_option(k, "--tip and the positions printed")
    k.add_argument("--json", action="store_true", help="machine-readable output")
    loads_cli.add_load_options(k)  # the joints that put the loaded tip on the target

    c = sub.add_parser("check", help="run the design checks only (no files)",
                       description="Run every check; exit 0 when nothing fails, 1 when a check fails.")
    c.add_argument("design", type=Path, help="design file")
    c.add_argument("--json", action="store_true", help="machine-readable output")
    c.add_argument("--problems", action="store_true", help="print only the warnings and failures (and the summary)")
    add_fea_parser(sub)
    loads_cli.add_stiffness_parser(sub)
    add_calibrate_parser(sub)
    add_explore_parser(sub)
    return ap


#: the frames of :mod:`cppr_fab.model.frames` (not imported here: it loads numpy; a test keeps them equal)
FRAMES = ("base", "notch1")


def _frame_option(parser, what: str) -> None:
    parser.add_argument("--frame", choices=FRAMES, default="base",
                        help=f"frame of {what}: base (default; origin at the outer tube's proximal end, z along the "
                        "unactuated axis, x the bending direction at theta = 0) or notch1 (the paper's: origin at "
                        "notch 1's base); docs/frames.md")


def _fix_negative_q(argv: list[str]) -> list[str]:
    """Let ``--q -4,4`` (and ``--tip``/``--direction -1,0,0``) through argparse (it would read -4,4
    as an option)."""
    out, i = [], 0
    while i < len(argv):
        if argv[i] in ("--q", "--tip", "--direction", "--gravity") and i + 1 < len(argv):
            out.append(f"{argv[i]}={argv[i + 1]}")
            i += 2
        else:
            out.append(argv[i])
            i += 1
    return out


def cmd_simulate(args) -> int:
    if args.figure and (args.joints is not None or args.load or args.gravity is not None):
        return _fail("--figure: draws one tube pair's shapes at --q (not with --joints, --load or --gravity)")
    if args.load or args.gravity is not None:
        if args.joints is not None:
            from cppr_fab.app import robot_loads_cli

            return robot_loads_cli.simulate(args, _load_robot(args.design))
        from cppr_fab.model.design import resolve

        return loads_cli.simulate(args, resolve(_load(args.design)).design)
    if args.joints is not None:
        return _simulate_joints(args)
    import numpy as np

    from cppr_fab.model import as_built, mechanics as mech
    from cppr_fab.model.design import resolve

    try:
        qs = [float(v) for v in args.q.split(",") if v.strip()]
    except ValueError:
        return _fail(f"--q: expected comma-separated numbers in mm, got {args.q!r}")
    from cppr_fab.app.design_file import schema

    limit = schema()["properties"]["actuation"]["properties"]["q_max"]["maximum"]
    if not qs or not all(np.isfinite(qs)) or max(map(abs, qs)) > limit:
        return _fail(f"--q: expected finite actuations in mm within [-{limit:g}, {limit:g}] "
                     f"(the bound of actuation.q_min/q_max), got {args.q!r}")
    resolved = resolve(_load(args.design))
    d = resolved.design
    p, solve = as_built.model(d, args.direction)  # the design's calibration block, if any
    try:
        state = solve(np.array(qs))
    except ValueError as e:
        return _fail(f"--q: {e}")
    from cppr_fab.checks.at_actuations import flags, judge_actuations, notes
    from cppr_fab.model import frames

    sh = mech.shape(p, state, d.tip_length)
    peak = mech.peak_strain(p, state)
    judged = judge_actuations(resolved, qs, peak)  # in the checked range? the made part's strain, strain_ok
    dz = d.base_length - frames.origin_z(args.frame, d.base_length)  # eq 13's origin is notch 1's base
    out = [{"q_mm": q, "tip_x_mm": float(sh.x[k, -1]), "tip_z_mm": float(sh.z[k, -1] + dz),
            "tip_angle_deg": float(np.degrees(sh.theta[k, -1])), "tau_N": float(state.tau[k]),
            "peak_strain": float(peak[k]), **judged["rows"][k]}
           for k, q in enumerate(qs)]
    band = as_built_output.band(args, d, qs)  # friction: both shapes (--shape), and --figure's PNG
    if args.shape:
        from cppr_fab.app.tracking_io import tracking_csv, tracking_json
        from cppr_fab.model.tracking import tracking_points

        tr = tracking_points(d, qs, args.frame, direction=args.direction)
        if not args.json:
            sys.stdout.write(tracking_csv(tr) if band is None else as_built_output.band_csv(*band))
            return EXIT_OK
        for r, conf in zip(out, tracking_json(tr)["configurations"]):
            r["points"] = conf["points"]
        for r, b in zip(out, as_built_output.band_json(*band) if band else ()):
            r["hysteresis"] = b
    if args.json:
        print(json.dumps({"name": d.name, "frame": args.frame, "strain_design": d.strain_design,
                          "q_range_mm": judged["q_range_mm"], **as_built_output.json_block(d, args.direction),
                          "strain_reading": judged["strain_reading"], "results": out}, indent=2))
    else:
        laser = out[0]["peak_strain_laser_cut"] is not None
        print(f"positions in the {frames.DESCRIPTIONS[args.frame]}")
        as_built_output.say(as_built_output.note(d, f"moving {args.direction}"), False)
        print(f"{'q mm':>9} {'tip x mm':>10} {'tip z mm':>10} {'angle deg':>10} {'tau N':>10} {'strain %':>9}"
              + (f" {'laser-cut %':>11}" if laser else ""))
        for r in out:
            print(f"{r['q_mm']:9.4f} {r['tip_x_mm']:10.4f} {r['tip_z_mm']:10.4f} {r['tip_angle_deg']:10.4f} "
                  f"{r['tau_N']:10.4f} {100 * r['peak_strain']:9.3f}"
                  + (f" {100 * r['peak_strain_laser_cut']:11.3f}" if laser else "") + flags(r))
        print(notes(judged, d.strain_design, out))
    return EXIT_OK


def _simulate_joints(args) -> int:
    from cppr_fab.app.robot_cli import cmd_simulate_joints

    return cmd_simulate_joints(args, _load_robot(args.design))


def cmd_ik(args) -> int:
    from cppr_fab.app.robot_cli import cmd_ik as run

    if args.load or args.gravity is not None:
        from cppr_fab.app import robot_loads_cli

        return robot_loads_cli.ik(args, _load_robot(args.design))
    return run(args, _load_robot(args.design))


def cmd_build(args) -> int:
    from cppr_fab.app.build import build

    robot = _load_robot(args.design)
    problem, fea = build_request(args, robot)
    if problem:
        return _fail(problem)
    if args.step:
        from cppr_fab.fabrication.step import step_available

        if not step_available():
            return _fail("build --step needs the optional extra 'step' (OpenCASCADE): pip install -e '.[step]'")
    args.target = args.out / robot.name
    args.before = _snapshot(args.target)
    if args.r12 and not args.quiet and all(s.design.fabrication.method != "laser" for s in robot.segments):
        print("note: --r12 does nothing for a print design (it adds R12 DXF flat patterns to laser builds)",
              file=sys.stderr)
    if robot.m > 1:
        from cppr_fab.app.robot_build import build_robot

        progress = _Progress(args.quiet, total=robot.m + 2)
        result = build_robot(robot, args.out, progress=progress, r12=args.r12, figures=not args.no_figures,
                             step=args.step)
    else:
        laser = robot.segments[0].design.fabrication.method == "laser"  # its files are read back: a stage more
        progress = _Progress(args.quiet, total=6 + bool(fea) + laser)
        result = build(robot.segments[0].design, args.out, progress=progress, r12=args.r12,
                       figures=not args.no_figures, fea=fea, step=args.step)
    from cppr_fab.report.check_lines import build_summary, problem_lines

    rows = result.checks or tuple((None, c) for c in result.report.get("checks", []))  # a robot: every segment's
    if not args.quiet:
        for w in result.report.get("warnings", []):
            print(f"warning: {w}", file=sys.stderr)
    for line in problem_lines(rows):  # -q keeps the failures: they are why the exit status is 1
        if not args.quiet or line.startswith("FAIL"):
            print(line, file=sys.stderr)
    if not args.quiet:
        print(f"checks: {build_summary(c for _, c in rows)}", file=sys.stderr)
    print(f"wrote {result.folder}")
    return EXIT_CHECK_FAILED if result.failures else EXIT_OK


def cmd_check(args) -> int:
    from cppr_fab import checks
    from cppr_fab.model.design import resolve
    from cppr_fab.app.prepare import validate_resolved

    robot = _load_robot(args.design)
    if robot.m > 1:
        return _check_robot(args, robot)
    resolved = resolve(robot.segments[0].design)
    validate_resolved(resolved)
    results = checks.run_checks(resolved)
    shown = [c for c in results if c.status != "pass"] if args.problems else results
    as_built_output.say(as_built_output.note(resolved.design, "kinematic checks"), args.json)
    if args.json:
        print(json.dumps([c.to_dict() for c in shown], indent=2))
    else:
        from cppr_fab.report.check_lines import check_line, summary

        for c in shown:
            print(check_line(c.to_dict()))
        print(summary(c.status for c in results))
    return checks.exit_status(results)


def _check_robot(args, robot) -> int:
    """``check`` of a multi-segment design: every segment's checks, then the cross-segment ones."""
    from cppr_fab import checks
    from cppr_fab.app.prepare import validate_resolved
    from cppr_fab.checks.robot import run_robot_checks
    from cppr_fab.model.robot import resolve_robot

    rr = resolve_robot(robot)
    for s in rr.segments:
        validate_resolved(s.resolved)
    per, cross = run_robot_checks(rr)
    as_built_output.say(as_built_output.robot_note([s.design for s in rr.segments], "kinematic checks"), args.json)
    from cppr_fab.checks.robot_load_cases import label

    rows = [(k + 1, c) for k, res in enumerate(per) for c in res] + [(label(c), c) for c in cross]
    results = [c for _, c in rows]
    shown = [(k, c) for k, c in rows if c.status != "pass"] if args.problems else rows
    if args.json:
        print(json.dumps([{"segment": None if k == "robot" else k, **c.to_dict()} for k, c in shown], indent=2))
    else:
        from cppr_fab.report.check_lines import check_line, summary

        for k, c in shown:
            print(check_line(c.to_dict(), k))
        print(summary(c.status for c in results))
    return checks.exit_status(results)


def cmd_compare(args) -> int:
    from cppr_fab.app.compare import compare, dumps_compare, table, write_compare
    from cppr_fab.model.design import resolve

    resolved = resolve(_load(args.design))
    result = compare(resolved, args.measured, args.frame)
    folder = write_compare(resolved, result, args.out)
    if args.json:
        sys.stdout.write(dumps_compare(result))
        return EXIT_OK
    print(table(result))
    print(f"wrote {folder}")
    return EXIT_OK


COMMANDS = {"fea": cmd_fea, "build": cmd_build, "design": cmd_design, "simulate": cmd_simulate, "check": cmd_check,
            "ik": cmd_ik, "compare": cmd_compare, "stiffness": lambda a: loads_cli.stiffness_command(a, _load_robot),
            "calibrate": cmd_calibrate, "explore": cmd_explore}


@contextlib.contextmanager
def cyclic_gc_paused(paused: bool, then_exit: bool = False):
    """Python's cyclic garbage collector off while ``paused``, then as it was.

    A command imports scipy, trimesh, ezdxf and matplotlib, and draws figures of thousands of
    artists: the collector's full passes scan every one of those objects again, 0.07 s of Table I's
    0.9 s ``build --no-figures`` and 0.14 s of the radial S-curve's 1.9 s ``build`` (measured with
    ``gc.callbacks``). What it would have freed, mostly the figures' reference cycles, is 15–30 MB
    (sec5 robot: 275 → 307 MB peak); plain reference counting still frees everything else (arrays,
    meshes). Turned back on, it first collects all that the command allocated (~0.09 s after a
    build): worth it in a long-lived caller (tests, a notebook), not in a process about to end, so
    with ``then_exit`` it stays off; the interpreter's own last pass at exit still frees every cycle
    (freezing the objects instead would skip that pass too, but leaves manifold3d's nanobind types
    unfreed, and nanobind prints a leak report on every exit). Whole processes, interleaved runs
    with and without the pause (medians of 7): the radial S-curve's ``build`` 2.06 → 1.91 s, Table
    I's ``build --no-figures`` 0.93 → 0.87 s and ``check`` 0.50 → 0.45 s; the robot's build 1 %.
    """
    was = gc.isenabled()
    if paused:
        gc.disable()
    try:
        yield
    finally:
        if was and not then_exit:
            gc.enable()


def main(argv: list[str] | None = None, *, then_exit: bool = False) -> int:
    """Run one command; its exit status (module docstring). Never raises for the user's input.

    The cyclic garbage collector is paused (:func:`cyclic_gc_paused`) except for the
    finite-element solves (``fea``, ``build --fea``): minutes long and bounded by memory, they
    keep it. ``then_exit``: the process ends after this command (the executable, :func:`run`): the
    collector is left off."""
    argv = _fix_negative_q(list(sys.argv[1:] if argv is None else argv))
    args = _parser().parse_args(argv)
    if isinstance(getattr(args, "out", None), Path):
        from cppr_fab.app.output import output_folder

        args.out = output_folder(args.out)  # -o missing/../o is o: make only the folder asked for
    solves_fea = args.command == "fea" or bool(getattr(args, "fea", False))
    with cyclic_gc_paused(not solves_fea, then_exit):
        return outcome(args, _command)


def _command(args) -> int:
    from cppr_fab.model.errors import DesignError

    try:
        return COMMANDS[args.command](args)
    except DesignError as e:
        print(f"cppr-fab: {e.format()}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as e:  # unreadable design, an output path that is a file, a full disk …
        return _fail(f"{e.strerror or e}: {e.filename}" if getattr(e, "filename", None) else str(e))
    except MemoryError:
        return _fail("out of memory")


def run() -> None:  # pragma: no cover - exercised through subprocesses
    """The ``cppr-fab`` executable: :func:`main`'s exit status; SIGINT and SIGTERM handled from
    the first line to the exit (:mod:`cppr_fab.app.signals`)."""
    from cppr_fab.app import signals

    try:
        signals.install()  # (``python -m cppr_fab`` did, before importing this module)
        # One BLAS thread unless the user asked otherwise: every array here is small, and numpy's and
        # scipy's OpenBLAS each start a thread pool on import that costs ~0.1 s of a 0.6 s command and
        # contends for the 2 cores; manifold3d's mesh booleans keep their own threads. Set here, before
        # any command imports numpy, so importing the library (tests, notebooks) changes nothing.
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
        code = main(then_exit=True)
    except BaseException as e:  # before the command began (the command's own are in outcome())
        code = signals.ended_early(e)
    signals.settled()  # from here a signal changes nothing and prints nothing
    try:
        sys.stdout.flush()
    except OSError:  # already reported by main(): let the interpreter's own last flush find
        # somewhere to write instead of printing an "Exception ignored" message
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    sys.stderr.flush()
    signals.leave(code)


if __name__ == "__main__":  # pragma: no cover
    run()

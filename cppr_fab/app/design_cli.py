"""``cppr-fab design``: a target curve (or a robot's targets) turned into a notch-table design file
that ``build`` accepts as is (the paper's Sec. III method)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cppr_fab.app.cli_common import load_robot_file
from cppr_fab.app.exits import EXIT_OK, snapshot


def add_design_parser(sub) -> argparse.ArgumentParser:
    d = sub.add_parser("design", help="turn a target curve into a notch-table design",
                       description="Run the paper's strain-limited maximum-stiffness design method and write "
                       "DIR/<name>.json, a complete design that 'cppr-fab build' accepts as is.")
    d.add_argument("design", type=Path, help="target design file")
    d.add_argument("-o", "--out", type=Path, default=Path("out"), help="output folder (default: out/)")
    return d


def _notch_table(resolved) -> str:
    r = resolved
    rows = r.design.notches.rows
    strain = r.strain.max(axis=1)
    lines = [f"{'j':>3} {'h mm':>9} {'g_o mm':>9} {'g_i mm':>9} {'phi_o':>5} {'kappa 1/mm':>11} {'strain':>9}"]
    for j, row in enumerate(rows):
        lines.append(f"{j + 1:>3} {row.h:9.4f} {row.g_outer:9.4f} {row.g_inner:9.4f} "
                     f"{'pi' if row.sign > 0 else '0':>5} {r.kappa[j]:11.6f} {strain[j]:9.6f}")
    lines.append(f"c = {r.design.notches.c:.4f} mm, q_design = {r.q:.4f} mm, tau = {r.tau:.4f} N, "
                 f"peak strain = {r.strain.max():.6f} (eps_FS = {r.design.strain_design:.6f}, "
                 f"benchmark notch {r.benchmark + 1})")
    return "\n".join(lines)


def cmd_design(args) -> int:
    from cppr_fab.model.design import resolve
    from cppr_fab.app.design_file import dumps
    from cppr_fab.app.output import write_file_atomic
    from cppr_fab.app.prepare import validate_resolved

    robot = load_robot_file(args.design)
    args.target = target = args.out / f"{robot.name}.json"
    args.before = snapshot(target)
    if robot.m > 1:
        return _design_robot(args, robot)
    resolved = resolve(robot.segments[0].design)
    validate_resolved(resolved)  # what we write must be a design 'build' accepts as is
    write_file_atomic(target, dumps(resolved.design).encode("utf-8"))
    for w in resolved.warnings:
        print(f"warning: {w}", file=sys.stderr)
    print(_notch_table(resolved))
    print(f"wrote {target}")
    return EXIT_OK


def _design_robot(args, robot) -> int:
    """``design`` of a multi-segment file: every segment's notch table and the transmissions fixed."""
    from cppr_fab.app.output import write_file_atomic
    from cppr_fab.app.prepare import validate_resolved
    from cppr_fab.app.robot_file import dumps_robot
    from cppr_fab.model.robot import resolve_robot

    rr = resolve_robot(robot)
    for s in rr.segments:
        validate_resolved(s.resolved)
    target = args.out / f"{robot.name}.json"
    write_file_atomic(target, dumps_robot(rr).encode("utf-8"))
    for k, s in enumerate(rr.segments):
        for w in s.resolved.warnings:
            print(f"warning: segment {k + 1}: {w}", file=sys.stderr)
        print(f"segment {k + 1} ({s.design.name}):")
        print(_notch_table(s.resolved))
        if s.pattern is not None:
            p = s.pattern
            print(f"transmission: {p.n} notches × 2 cuts, h = {p.h:.4f} mm, gap = {p.gap:.4f} mm, "
                  f"g_outer = {p.g_outer:.4f} mm, g_inner = {p.g_inner:.4f} mm, from {p.s_start:.4f} to {p.s_end:.4f} mm")
    print(f"wrote {target}")
    return EXIT_OK

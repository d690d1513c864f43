"""The ``cppr-fab fea`` subcommand: FEA of a design's notch cells, or the paper's Fig. 5 study.

Its own module so that the shared CLI stays small; like the CLI, only the standard library is
imported at start-up and the optional ``fea`` extra only inside the command.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from cppr_fab.app.cli_common import Progress, fail as _fail
from cppr_fab.app.exits import EXIT_OK
from cppr_fab.app.fea_check import missing_extra, notch_indices
def add_build_options(b) -> None:
    """``build --fea [--fea-notches LIST|all]``: the FEA check's section in the build's report."""
    b.add_argument("--fea", action="store_true", help="also solve notch cells by FEA (as 'cppr-fab fea') and put "
                   "gamma_FEA, (EI)_FEA, the tip with them and check C508 in the report (extra 'fea')")
    b.add_argument("--fea-notches", metavar="LIST", help="with --fea: 1-based notches, e.g. 1,4,7, or 'all' "
                   "(default: the benchmark notch)")


def build_request(args, robot) -> tuple[str | None, str | None]:
    """(error message or None, the notch spec for :func:`cppr_fab.app.build.build`) of ``build``'s FEA
    options; checked before anything is built or written."""
    if args.fea_notches is not None and not args.fea:
        return "--fea-notches needs --fea", None
    if not args.fea:
        return None, None
    if robot.m > 1:
        return (f"--fea takes one tube pair; the file has {robot.m} segments (run 'cppr-fab fea' on a "
                "segment's own design file)"), None
    # an empty --fea-notches "" is a bad list (refused once the notch count is known), not the default
    return missing_extra("build --fea"), ("benchmark" if args.fea_notches is None else args.fea_notches)


def add_fea_parser(sub) -> None:
    """Add the ``fea`` subparser to the CLI's subparsers."""
    f = sub.add_parser("fea", help="finite-element check of the beam model on the notch cells (extra 'fea')",
                       description="Solve each chosen notch's periodic cell (c/2, notch, c/2) of both tubes in pure "
                       "bending (P2 tetrahedra, two mesh refinements) and compare gamma and EI with the model, then "
                       "the tip at q_design with the FEA values. Or run the paper's Fig. 5 study (--study fig5). "
                       "Needs pip install -e '.[fea]'.")
    f.add_argument("design", type=Path, nargs="?", help="design file (a target is designed first)")
    which = f.add_mutually_exclusive_group()
    which.add_argument("--notches", help="1-based notches, e.g. 1,4,7 (default: the benchmark notch)")
    which.add_argument("--all", action="store_true", help="every notch")
    f.add_argument("--study", choices=["fig5"], help="the paper's Fig. 5 study instead of a design")
    f.add_argument("--no-fine", action="store_true", help="skip the fine mesh (no convergence check)")
    f.add_argument("--json", action="store_true", help="machine-readable output")
    f.add_argument("-o", "--out", type=Path, help="also write fea.json (design) or fig5.csv/json/png (study) here")
    f.add_argument("--scheduler", metavar="ADDRESS", help="solve the cells as tasks on a running Dask scheduler, "
                   "e.g. tcp://10.0.0.5:8786 (extra 'explore')")
    f.add_argument("--workers", type=int, metavar="N", help="solve the cells as tasks on a local Dask cluster of N "
                   "worker processes (extra 'explore'; default, or 0: one by one in this process)")


def _cells_on_dask(args, stack, label):
    """None (the cells solved here, one by one), or the ``mapper`` that solves them as Dask tasks on
    the cluster ``--scheduler``/``--workers`` asks for (progress: ``label(item)`` as each finishes);
    the client and a local cluster close with ``stack``. Raises ConnectionError naming an address
    that does not answer."""
    if args.scheduler is None and not args.workers:
        return None
    from cppr_fab.app import dask_engine as engine

    inner, client = engine.open_client(args.scheduler, args.workers)
    stack.enter_context(inner)

    def mapper(fn, items):
        progress = Progress(args.json, len(items))
        return engine.map_ordered(client, fn, items, done=lambda k: progress(f"{label(items[k])} solved"))
    return mapper


def _engine_problem(args) -> str | None:
    """Why ``--scheduler``/``--workers`` cannot run (bad value, the extra missing), else None."""
    from cppr_fab.app import dask_engine as engine

    problem = engine.workers_problem(args.workers, args.scheduler)
    if problem or (args.scheduler is None and not args.workers):
        return problem
    return engine.missing_extra("fea --scheduler/--workers")


def cmd_fea(args) -> int:
    """``cppr-fab fea``: the notch cells of a design, or the Fig. 5 study."""
    missing = missing_extra("the fea command")
    if missing:
        return _fail(missing)
    problem = _engine_problem(args)
    if problem:
        return _fail(problem)
    import contextlib

    with contextlib.ExitStack() as stack:
        try:
            return _fea(args, stack)
        except ConnectionError as e:
            return _fail(str(e))
        except Exception as e:
            from cppr_fab.app.dask_engine import is_cluster_failure

            if not is_cluster_failure(e):
                raise
            return _fail(f"the Dask cluster failed ({type(e).__name__}: {e})")


def _fea(args, stack) -> int:
    from cppr_fab.app.output import write_file_atomic

    if args.study:
        if args.design is not None or args.notches or args.all:
            return _fail("--study takes no design file, --notches or --all")
        from cppr_fab.fea.study import CSV_FIELDS, FIG5_CONFIGS, FIG5_G, fig5_study, trends_hold
        from cppr_fab.report.fea_figures import fig5_png

        progress = Progress(args.json, len(FIG5_CONFIGS) * len(FIG5_G))
        mapper = _cells_on_dask(args, stack, lambda p: f"h* {p[0]:g} c* {p[1]:g} g* {p[2]:g}")
        rows = fig5_study(fine=not args.no_fine, progress=progress, mapper=mapper)
        trends = trends_hold(rows)
        csv = ",".join(CSV_FIELDS) + "\n" + "".join(",".join(f"{r[k]:.9g}" for k in CSV_FIELDS) + "\n" for r in rows)
        doc = json.dumps({"rows": rows, "trends": trends}, indent=2, sort_keys=True)
        if args.out is not None:
            write_file_atomic(args.out / "fig5.csv", csv.encode())
            write_file_atomic(args.out / "fig5.json", doc.encode())
            write_file_atomic(args.out / "fig5.png", fig5_png(rows))
        print(doc if args.json else csv + "".join(f"{k}: {v}\n" for k, v in trends.items()), end="")
        return EXIT_OK
    if args.design is None:
        return _fail("fea needs a design file or --study fig5")
    from cppr_fab.fea.design_check import check_design
    from cppr_fab.model.design import resolve

    from cppr_fab.app.cli_common import load as _load

    resolved = resolve(_load(args.design))
    try:
        idx = notch_indices("all" if args.all else args.notches, resolved.design.notches.n, resolved.benchmark)
    except ValueError as e:
        return _fail(f"--notches: {e}")
    progress = Progress(args.json, 2 * len(idx))
    mapper = _cells_on_dask(args, stack, lambda c: f"cell g {c.g:.4g} mm, h {c.h:.4g} mm of the {c.section.od:g} mm tube")
    try:
        res = check_design(resolved.design, resolved.q, idx, fine=not args.no_fine, progress=progress, mapper=mapper)
    except ValueError as e:  # a cell the swept mesh cannot describe (a flat cut past the bore)
        return _fail(str(e))
    from cppr_fab.checks.validity import fea_neutral_axis
    from cppr_fab.report.fea_figures import fea_markdown

    checks = fea_neutral_axis(res["notches"])
    res["checks"] = [c.to_dict() for c in checks]
    doc = json.dumps(res, indent=2, sort_keys=True)
    if args.out is not None:
        write_file_atomic(args.out / f"{resolved.design.name}.fea.json", doc.encode())
        write_file_atomic(args.out / f"{resolved.design.name}.fea.md",
                          fea_markdown(resolved.design.name, res, checks).encode())
    if args.json:
        print(doc)
        return EXIT_OK
    print(f"cells of the part {res['geometry']}")
    print(f"{'j':>3} {'tube':>5} {'gamma_bar':>10} {'gamma_FEA':>10} {'ratio':>7} {'EI_FEA/EI':>9} {'fine diff':>9}")
    for r in res["notches"]:
        for tube in ("outer", "inner"):
            t = r[tube]
            flag = "  C508 warn: |gamma_FEA - gamma_bar| > 5 %" if t["gamma_off"] else ""
            print(f"{r['notch']:>3} {tube:>5} {t['default']['gamma_model']:10.5f} {t['default']['gamma_ends']:10.5f} "
                  f"{t['gamma_ratio']:7.4f} {t['EI_ratio']:9.4f} {t['relative_difference']['gamma_ends']:9.2e}{flag}")
    from cppr_fab.report.fea_figures import fea_meaning_lines, fea_tip_lines

    for line in fea_tip_lines(res) + fea_meaning_lines(res):
        print(line)
    return EXIT_OK

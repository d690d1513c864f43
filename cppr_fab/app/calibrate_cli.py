"""``cppr-fab calibrate``: the as-built terms fitted to a tracked robot (docs/as-built.md).

Reads a design and a measurement in ``compare``'s CSV format plus an optional ``pass`` column
(1 = moving outward, 2 = coming back, as the paper's Fig. 14; absent: every row is Pass 1), fits
the chosen terms (:mod:`cppr_fab.model.calibration`), refits on every other q to score the q it
did not see, and writes

- ``DIR/<name>_calibrated.json``: the design file with a ``calibration`` block (valid input to
  every command; simulate and compare use it);
- ``DIR/<name>_calibration/``: calibration.json, calibration.md and fig_calibration.png.

Every input is checked before anything is written: a bad CSV, too few points for the parameters,
an unknown parameter name or a q the model cannot reach is exit 2 naming it, nothing written.
"""

from __future__ import annotations

import csv
import io
import json
import sys
from pathlib import Path

__all__ = ["add_calibrate_parser", "cmd_calibrate", "read_passes"]

DEFAULT_FIT = "clearance,friction,depth_offset"
#: the terms --fit knows (model.calibration.PARAMETERS; named here so --help imports no numpy)
KNOWN = ("clearance", "friction", "depth_offset", "depth_offset_outer", "depth_offset_inner", "modulus_ratio",
         "first_notch_release")


def add_calibrate_parser(sub) -> None:
    p = sub.add_parser("calibrate", help="fit clearance, friction, depth offset … to measured tracking points",
                       description="Fit the as-built terms (docs/as-built.md) to measured notch bases (compare's CSV "
                       "q_mm,notch,x_mm,z_mm[,angle_deg] plus an optional pass column: 1 moving outward, 2 coming "
                       "back) by least squares within physical bounds; report 95 % intervals, correlations and a "
                       "hold-out score (fit on every other q, the paper's RMS error on the others); write "
                       "DIR/<name>_calibrated.json and DIR/<name>_calibration/.")
    p.add_argument("design", type=Path, help="design file (one tube pair; a target is designed first)")
    p.add_argument("measured", type=Path, help="CSV of measured points, with an optional pass column")
    p.add_argument("--fit", default=DEFAULT_FIT, help=f"comma-separated terms to fit (default {DEFAULT_FIT}); "
                   "known: " + ", ".join(KNOWN))
    p.add_argument("--segment", type=int, metavar="K", help="a multi-segment file: calibrate segment K (1 = "
                   "proximal), measured with every other segment at q = 0 and theta = 0, in the robot base frame; "
                   "writes the robot file with segments[K-1].calibration")
    p.add_argument("-o", "--out", type=Path, default=Path("out"), help="output folder (default: out/)")
    p.add_argument("--json", action="store_true", help="print calibration.json instead of the summary")


def read_passes(text: str, n: int, source: str):
    """(q (m,), direction (m,) ±1, bases (m, n, 2), lines (m,)) from a measurement CSV.

    The ``pass`` column is split off here; each pass's rows go to compare's reader
    (:func:`cppr_fab.app.tracking_io.read_measured_csv`) with the other rows blanked, so its line
    numbers stay the file's. MeasurementError naming the line and column of every problem.
    """
    import numpy as np

    from cppr_fab.app.tracking_io import MeasurementError, read_measured_csv
    from cppr_fab.model.errors import Problem

    rows = list(csv.reader(io.StringIO(text)))
    header = [h.strip() for h in rows[0]] if rows else []
    if "pass" not in header:
        m = read_measured_csv(text, n, source)
        return m.q, np.ones_like(m.q), m.bases, m.rows
    k = header.index("pass")
    texts: dict[int, list[list[str]]] = {}
    problems = []
    passes = []
    for line, row in enumerate(rows[1:], start=2):
        if not any(c.strip() for c in row) or len(row) != len(header):
            passes.append(None)  # blank, or a field count compare's reader reports (given to Pass 1)
            continue
        cell = row[k].strip()
        if cell not in ("1", "2"):
            problems.append(Problem(f"{source}: line {line}, column pass", "must be 1 (moving outward) or 2 "
                                    "(coming back)", cell))
        passes.append(int(cell) if cell in ("1", "2") else None)
    if problems:
        raise MeasurementError(problems)
    out = []
    for which in sorted({p for p in passes if p is not None}):
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(header[:k] + header[k + 1:])
        for row, p in zip(rows[1:], passes):
            if p == which:
                w.writerow(row[:k] + row[k + 1:])
            elif p is None and which == 1 and any(c.strip() for c in row):
                w.writerow(row)
            else:
                w.writerow([])
        m = read_measured_csv(buf.getvalue(), n, source)
        out.append((m, +1.0 if which == 1 else -1.0))
    q = np.concatenate([m.q for m, _ in out])
    direction = np.concatenate([np.full(m.q.shape, s) for m, s in out])
    bases = np.concatenate([m.bases for m, _ in out])
    lines = tuple(x for m, _ in out for x in m.rows)
    return q, direction, bases, lines


def _problem(where: str, message: str, value=None):
    from cppr_fab.model.errors import DesignError, Problem

    return DesignError(Problem(where, message, value))


def _plain(x):
    import math

    x = float(x)
    return x if math.isfinite(x) else None


def calibrate(resolved, design_data: dict, csv_text: str, source: str, names: tuple[str, ...], base=None,
              segment: int | None = None) -> dict:
    """calibration.json's content, the calibrated design file's data and the figure's arrays; raises
    DesignError (exit 2) for bad input. ``base``: a robot segment's coupled pairs (the others held,
    :func:`cppr_fab.app.calibrate_robot.held_pairs`), ``segment`` its 0-based index in ``design_data``."""
    import numpy as np

    from cppr_fab.app.tracking_io import MeasurementError
    from cppr_fab.model import as_built as ab
    from cppr_fab.model import calibration as cal
    from cppr_fab.model.errors import Problem

    d = resolved.design
    n = d.notches.n
    unknown = [x for x in names if x not in cal.PARAMETERS]
    if unknown or not names or len(set(names)) != len(names):
        raise _problem("--fit", "must name distinct terms from " + ", ".join(cal.PARAMETERS),
                       ",".join(names) if not unknown else unknown[0])
    if "depth_offset" in names and ({"depth_offset_outer", "depth_offset_inner"} & set(names)):
        raise _problem("--fit", "depth_offset sets both tubes' offsets: give it or depth_offset_outer/inner, not both")
    q, direction, bases, lines = read_passes(csv_text, n, source)
    # measured in the robot base frame, as compare reads them (docs/frames.md); the fit works in eq 13's
    bases = bases - [0.0, d.base_length]
    start = ab.from_block(d.extras.get("calibration"))
    try:
        for k in range(q.size):  # every configuration solvable, each error by its line
            ab.tracking(d, q[k:k + 1], start, direction[k], base)
    except ValueError as e:
        raise MeasurementError(Problem(f"{source}: line {lines[k]}, column q_mm", str(e), float(q[k]))) from None
    data = cal.Data(q=q, direction=direction, bases=bases)
    if bases.size <= len(names):
        raise _problem(source, f"{bases.size // 2} measured notch bases ({bases.size} residuals) cannot fit "
                       f"{len(names)} term(s) ({', '.join(names)}): more residuals than terms are needed")
    qs = np.unique(q)
    train = np.isin(q, qs[0::2])
    hold = None
    if qs.size >= 2 and bases[train].size > len(names):
        hold = cal.holdout(d, data, names, start, base)
    f = cal.fit(d, data, names, start, base)
    L = float(d.notches.segment_length() + d.tip_length)
    params = []
    lo, hi = cal.bounds(d, names)
    for k, name in enumerate(names):
        params.append({"name": name, "unit": cal.UNITS[name], "value": float(f.values[k]),
                       "stderr": _plain(f.stderr[k]), "ci95": [_plain(f.values[k] - f.ci95[k]),
                                                               _plain(f.values[k] + f.ci95[k])],
                       "bounds": [float(lo[k]), float(hi[k])]})
    confs = [{"q_mm": float(q[k]), "pass": 1 if direction[k] > 0 else 2, "line": lines[k],
              "rms_before_share_of_length": float(f.rms_before[k]), "rms_after_share_of_length": float(f.rms_after[k]),
              "rms_before_mm": float(f.rms_before[k] * L), "rms_after_mm": float(f.rms_after[k] * L)}
             for k in range(q.size)]
    if hold is None:
        holdout = {"skipped": "needs at least two different q and more residuals than terms on every other q"}
    else:
        ti = hold["test_index"]
        holdout = {"train_q_mm": [float(v) for v in hold["train_q"]],
                   "fit": {nm: float(v) for nm, v in zip(names, hold["fit"].values)},
                   "test": [{"q_mm": float(q[i]), "pass": 1 if direction[i] > 0 else 2, "line": lines[i],
                             "rms_before_share_of_length": float(b), "rms_after_share_of_length": float(a)}
                            for i, b, a in zip(ti, hold["rms_before"], hold["rms_after"])],
                   "mean_before_share_of_length": float(np.mean(hold["rms_before"])),
                   "mean_after_share_of_length": float(np.mean(hold["rms_after"]))}
    block = {**{k: v for k, v in ab.to_block(f.as_built).items()},
             "source": f"cppr-fab calibrate {Path(source).name} --fit {','.join(names)}"}
    if segment is None:
        calibrated = {**design_data, "calibration": block}
    else:  # the robot file with this segment's block
        segs = [dict(x) for x in design_data["segments"]]
        segs[segment]["calibration"] = block
        calibrated = {**design_data, "segments": segs}
    before = ab.tracking(d, q, start, direction, base)
    after = ab.tracking(d, q, f.as_built, direction, base)
    pts = lambda tr: np.stack([tr.x, tr.z], axis=-1)  # noqa: E731 - (m, n + 1, 2) bases and tip
    corr = [[_plain(v) for v in row] for row in f.corr]
    # the hysteresis band of the calibrated robot: how far its tip lies apart moving out and back
    out_tip, back_tip = (ab.tracking(d, qs, f.as_built, s_, base) for s_ in (ab.OUT, ab.BACK))
    band = np.hypot(out_tip.x[:, -1] - back_tip.x[:, -1], out_tip.z[:, -1] - back_tip.z[:, -1])
    return {"name": d.name, "source": source, "length_mm": L, "notches": n, "fit": list(names),
            **({} if segment is None else {"segment": segment + 1,
                                           "held": "every other segment at q = 0, theta = 0 (straight)"}),
            "definition": "RMS = sqrt(sum_j |P_j - P^_j|^2 / n) / L over the n notch bases (paper Sec. IV-C)",
            "parameters": params, "correlation": {"names": list(names), "matrix": corr},
            "warnings": list(f.warnings), "residual_rms_mm": f.residual_rms_mm, "degrees_of_freedom": f.dof,
            "solver": f.message,
            "in_sample": {"mean_before_share_of_length": float(np.mean(f.rms_before)),
                          "mean_after_share_of_length": float(np.mean(f.rms_after)), "configurations": confs},
            "holdout": holdout, "calibration": block,
            "hysteresis_band": [{"q_mm": float(v), "tip_out_back_mm": float(b)} for v, b in zip(qs, band)],
            "_calibrated": calibrated, "_figure": (q, direction, bases, pts(before), pts(after), f.rms_before,
                                                     f.rms_after)}


def markdown(result: dict) -> str:
    """calibration.md: the terms with their intervals, warnings, and the RMS before/after per q and pass."""
    r = result
    out = [f"# Calibration of {r['name']}", "", f"Measured: `{r['source']}`; fitted: {', '.join(r['fit'])}. "
           f"RMS shape error: the paper's (Sec. IV-C), over the {r['notches']} notch bases, as a share of "
           f"L = {r['length_mm']:.4g} mm. Model: docs/as-built.md.", "", "| term | value | 95 % interval | bounds |",
           "|---|---|---|---|"]
    for p in r["parameters"]:
        ci = "—" if None in p["ci95"] else f"{p['ci95'][0]:.4g} … {p['ci95'][1]:.4g}"
        out.append(f"| {p['name']} | {p['value']:.4g} {p['unit']} | {ci} | {p['bounds'][0]:.4g} … "
                   f"{p['bounds'][1]:.4g} |")
    out += ["", f"Residual RMS {r['residual_rms_mm']:.4g} mm per coordinate, {r['degrees_of_freedom']} degrees of "
            "freedom.", ""]
    names = r["correlation"]["names"]
    if len(names) > 1:
        out += ["Correlations:", "", "| | " + " | ".join(names) + " |", "|---" * (len(names) + 1) + "|"]
        for nm, row in zip(names, r["correlation"]["matrix"]):
            out.append(f"| {nm} | " + " | ".join("—" if v is None else f"{v:+.3f}" for v in row) + " |")
        out.append("")
    out += [f"**Warning:** {w}" for w in r["warnings"]] + ([""] if r["warnings"] else [])
    ins = r["in_sample"]
    out += ["## In sample", "", f"Mean RMS before {100 * ins['mean_before_share_of_length']:.3g} %, after "
            f"{100 * ins['mean_after_share_of_length']:.3g} % of L.", "",
            "| q mm | pass | before % of L | after % of L |", "|---|---|---|---|"]
    out += [f"| {c['q_mm']:.4g} | {c['pass']} | {100 * c['rms_before_share_of_length']:.3g} | "
            f"{100 * c['rms_after_share_of_length']:.3g} |" for c in ins["configurations"]]
    h = r["holdout"]
    out += ["", "## Hold-out (fitted on every other q, scored on the others)", ""]
    if "skipped" in h:
        out.append(f"Skipped: {h['skipped']}.")
    else:
        out += [f"Fitted on q = {', '.join(f'{v:.4g}' for v in h['train_q_mm'])} mm: "
                + ", ".join(f"{k} = {v:.4g}" for k, v in h["fit"].items()) + ".", "",
                f"Mean RMS on the unseen q: before {100 * h['mean_before_share_of_length']:.3g} %, after "
                f"{100 * h['mean_after_share_of_length']:.3g} % of L.", "",
                "| q mm | pass | before % of L | after % of L |", "|---|---|---|---|"]
        out += [f"| {c['q_mm']:.4g} | {c['pass']} | {100 * c['rms_before_share_of_length']:.3g} | "
                f"{100 * c['rms_after_share_of_length']:.3g} |" for c in h["test"]]
    out += ["", "## Hysteresis band of the calibrated robot", "", "Tip distance between the shapes moving out "
            "(Pass 1) and coming back (Pass 2) at each measured q:", "", "| q mm | tip out–back mm |", "|---|---|"]
    out += [f"| {b['q_mm']:.4g} | {b['tip_out_back_mm']:.4g} |" for b in r["hysteresis_band"]]
    out += ["", "![measured against the model before and after](fig_calibration.png)", ""]
    return "\n".join(out)


def cmd_calibrate(args) -> int:
    from cppr_fab.app.cli_common import load as _load
    from cppr_fab.app.output import StagingFolder, write_file_atomic
    from cppr_fab.report.calibration import figure_calibration

    from cppr_fab.app.calibrate_robot import segment_to_fit

    resolved, base, segment, name = segment_to_fit(args.design, args.segment, _load)
    if not args.measured.is_file():
        raise FileNotFoundError(f"no such measurement file: {args.measured}")
    names = tuple(x.strip() for x in args.fit.split(",") if x.strip())
    design_data = json.loads(args.design.read_text(encoding="utf-8-sig"))
    result = calibrate(resolved, design_data, args.measured.read_text(encoding="utf-8-sig"), str(args.measured), names,
                       base, segment)
    png = figure_calibration(resolved.design.name, *result["_figure"])
    shown = {k: v for k, v in result.items() if not k.startswith("_")}
    text = json.dumps(shown, indent=2, allow_nan=False) + "\n"
    dest = args.out / f"{resolved.design.name}_calibration"
    with StagingFolder(dest) as stage:
        stage.write("calibration.json", text.encode())
        stage.write("calibration.md", markdown(shown).encode())
        stage.write("fig_calibration.png", png)
        stage.commit()
    design_path = args.out / f"{name}_calibrated.json"
    write_file_atomic(design_path, (json.dumps(result["_calibrated"], indent=2) + "\n").encode())
    if args.json:
        sys.stdout.write(text)
        return 0
    for p in shown["parameters"]:
        ci = "—" if None in p["ci95"] else f"[{p['ci95'][0]:.4g}, {p['ci95'][1]:.4g}]"
        print(f"{p['name']:>20} = {p['value']:.4g} {p['unit']:<3} 95 % {ci}")
    for w in shown["warnings"]:
        print(f"warning: {w}")
    ins, h = shown["in_sample"], shown["holdout"]
    print(f"RMS shape error (mean, % of L): in sample {100 * ins['mean_before_share_of_length']:.3g} -> "
          f"{100 * ins['mean_after_share_of_length']:.3g}" + ("" if "skipped" in h else
          f"; hold-out {100 * h['mean_before_share_of_length']:.3g} -> {100 * h['mean_after_share_of_length']:.3g}"))
    print(f"wrote {design_path} and {dest}")
    return 0

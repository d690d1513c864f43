"""``cppr-fab build``: every output of a design, written into DIR/<name>/ all at once.

The pipeline is design → validate → meshes → print files → laser files → checks → report. All
files are written into a staging folder beside the destination and swapped in only when every
one of them exists, so a failed build leaves an earlier DIR/<name>/ untouched.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from cppr_fab.model import mechanics as mech
from cppr_fab.model.design import Resolved, resolve
from cppr_fab.app.design_file import dumps
from cppr_fab.model.values import Design
from cppr_fab.app.output import StagingFolder
from cppr_fab.app.prepare import validate_resolved
from cppr_fab.app.tracking_io import tracking_csv, tracking_json
from cppr_fab.model.tracking import tracking_points

TUBES = ("outer", "inner")


@dataclass(frozen=True)
class BuildResult:
    folder: Path
    files: list[str]
    failures: list[str] = field(default_factory=list)
    report: dict = field(default_factory=dict)
    #: (segment, check dict) of every check a robot build ran: 1-based segment, "robot" across
    #: segments; empty for a single tube pair, whose checks are ``report["checks"]``
    checks: tuple = ()


def notch_report(resolved: Resolved) -> list[dict]:
    """Per-notch rows of report.json (mm, mm⁴, 1/mm; angles in rad)."""
    d = resolved.design
    p = mech.notch_pairs(d)
    z = d.notches.z_bases(d.base_length)
    peak = resolved.strain.max(axis=1)
    rows = []
    for j, row in enumerate(d.notches.rows):
        rows.append({
            "index": j + 1, "z_base": z[j], "h": row.h, "c": d.notches.c,
            "g_outer": row.g_outer, "g_inner": row.g_inner,
            "phi_outer": row.phi_outer, "phi_inner": row.phi_inner,
            "gamma_outer": float(p.gamma_o[j]), "gamma_inner": float(p.gamma_i[j]), "d": float(p.d[j]),
            "I_outer": float(p.I_o[j]), "I_inner": float(p.I_i[j]),
            "kappa_design": float(resolved.kappa[j]), "strain_design": float(peak[j]),
            "strain_edges_design": [float(v) for v in resolved.strain[j]],
        })
    return rows


def base_report(resolved: Resolved) -> dict:
    d = resolved.design
    out = {
        "format": 1,
        "name": d.name,
        "section": d.shape,
        "cut": d.cut,
        "method": d.fabrication.method,
        "units": {"length": "mm", "force": "N", "second_moment": "mm^4", "curvature": "1/mm", "angle": "rad"},
        "tubes_stock": {t: {"od": tube.od, "wall": tube.wall, "material": tube.material.name,
                            "E_MPa": tube.E, "strain_max": tube.material.strain_max}
                        for t, tube in zip(TUBES, (d.outer, d.inner))},
        "strain_design_limit": d.strain_design,
        "q_design": resolved.q,
        "tau_design_N": resolved.tau,
        "benchmark_notch": resolved.benchmark + 1,
        "lengths": {"outer": d.outer_length, "inner": d.inner_length, "base_length": d.base_length,
                    "tip_length": d.tip_length, "inner_extension": d.inner_extension},
        "notches": notch_report(resolved),
        "warnings": list(resolved.warnings),
    }
    fit = target_fit(resolved)
    if fit is not None:
        out["target_fit"] = fit
    return out


def target_fit(resolved: Resolved) -> dict | None:
    """How the designed robot at q_design matches the desired curve it was designed for (eq 15).

    The sampling zeroes only the error normal to the curve at each sample, so both the full
    distance and the tip heading are reported.
    """
    if resolved.samples is None or resolved.curve is None:
        return None
    d = resolved.design
    p = mech.notch_pairs(d)
    sh = mech.shape(p, mech.solve_q(p, [resolved.q]), 0.0)
    pts = np.stack([sh.x[0], sh.z[0]], axis=-1)
    err = np.linalg.norm(pts - resolved.samples, axis=1)
    L = resolved.curve.length
    want = float(np.degrees(resolved.curve.heading(L)))
    got = float(np.degrees(sh.theta[0, -1]))
    return {
        "length_mm": L,
        "position_error_mm": [float(e) for e in err],
        "max_position_error_mm": float(err.max()),
        "max_position_error_share_of_length": float(err.max() / L),
        "tip_angle_desired_deg": want,
        "tip_angle_design_deg": got,
        "tip_angle_error_deg": got - want,
    }


def build(design: Design, out_dir: Path, *, progress: Callable[[str], None] = lambda m: None,
          r12: bool = False, figures: bool = True, fea: str | None = None, step: bool | None = None) -> BuildResult:
    """Write every output of ``design`` into ``out_dir / design.name``; returns what was written.

    ``figures=False`` skips the report's PNG figures and report.html (batch sweeps): report.md then
    says so and links none, and matplotlib is never imported. ``fea``: also the FEA check of these notches
    ("benchmark", "all" or a 1-based list "1,4,7"; needs the ``fea`` extra): report.json's ``fea``,
    C508 among the checks and a section of report.md. ``step``: write the exact STEP solids (True;
    needs the ``step`` extra), skip them (False) or write them when the extra is installed (None).
    Raises DesignError /
    InfeasibleDesign before anything is written.
    """
    progress("designing" if design.notches is None else "resolving the notch table")
    resolved = resolve(design)
    if fea is not None:  # a bad --fea-notches is refused now, not after the meshes are built
        from cppr_fab.app.fea_check import build_notches

        fea = build_notches(resolved, fea)
    report, results, _, _ = _build_into(resolved, out_dir, progress, r12, figures, fea, step=step)
    failures = [f"{c.code} {c.name}" + (f" notch {c.notch}" if c.notch else "") + f": {c.message}"
                for c in results if c.status == "fail"]
    return BuildResult(folder=out_dir / resolved.design.name, files=report["files"], failures=failures, report=report)


def tracking_qs(resolved: Resolved, q_range: dict, count: int = 9) -> np.ndarray:
    """Actuations of the tracking table: ``count`` even steps over the checked range, 0 and the
    design point, sorted, each rounded to 1 µm (a lab steps its actuator to such values)."""
    q = np.concatenate([np.linspace(q_range["q_min"], q_range["q_max"], count), [0.0, resolved.q]])
    return np.unique(np.round(q, 3))


def want_step(step: bool | None) -> bool:
    """Whether a build writes STEP files: ``True`` (``--step``: the caller has checked the extra is
    there), ``False`` (``--no-step``), ``None``: whenever the ``step`` extra imports."""
    if step is None:
        from cppr_fab.fabrication.step import step_available

        return step_available()
    return bool(step)


def _build_into(resolved: Resolved, out_dir: Path, progress, r12: bool, figures: bool,
                fea: list[int] | None = None, folder=StagingFolder, step: bool | None = False,
                stiffness_curves: bool = True) -> tuple[dict, list, object, dict]:
    """Validate, then write every file of ``resolved`` into ``out_dir / name`` through a staging folder
    (``folder=PlainFolder``: written in place, inside a robot's staging folder). ``fea``: the 0-based
    notches to solve by FEA, if any. Returns the report, the check results, the tube meshes and their
    3MF text (:func:`~cppr_fab.fabrication.threemf.mesh_xml`; a robot's assembly reuses both)."""
    d = resolved.design
    validate_resolved(resolved)

    from cppr_fab import checks
    from cppr_fab.fabrication import meshes as geometry
    from cppr_fab.fabrication import placement
    from cppr_fab.fabrication.threemf import mesh_xml, threemf_bytes
    from cppr_fab.fabrication.verify import verify_pose, verify_tube
    from cppr_fab.fabrication.plate import GAP_MM, MARGIN_MM, plate_parts, slicer_settings
    from cppr_fab.report.print_sheet import filament

    progress("building and verifying meshes")
    meshes = geometry.build_meshes(d)
    flips = {t: placement.backbones_down(d, t) for t in TUBES}
    posed = {t: geometry.print_pose(getattr(meshes, t), flip=flips[t]) for t in TUBES}
    bed = [float(v) for v in d.fabrication.printer["bed_mm"]]
    layout, on_plate = plate_parts([(t, posed[t]) for t in TUBES], bed)
    # every mesh written is checked (C610): the design-frame mesh (assembly.3mf) against the section
    # model, its print-pose (STL) and plate (plate.3mf) copies as rigid motions of it
    verified = {t: verify_pose(getattr(meshes, t), posed[t], verify_tube(d, t, getattr(meshes, t))) for t in TUBES}
    for t, placed in on_plate:
        verified[t] = verify_pose(getattr(meshes, t), placed, verified[t])
    laser_files, laser_verified, plan = {}, {}, None
    if d.fabrication.method == "laser":
        progress("making the laser jobs and reading them back against the meshes")
        plan = _laser_plan(d)
        laser_files, laser_verified = _laser_files(d, meshes, r12, plan)
    progress("running checks")
    sw = checks.sweep(resolved)  # one solve over the actuation range for the checks, q_range and report
    results = (checks.run_checks(resolved, sw=sw) + checks.mesh_checks(verified)
               + checks.laser_checks(laser_verified))
    report = base_report(resolved)
    if fea is not None:
        progress("solving notch cells by FEA")
        from cppr_fab.app.fea_check import design_check

        report["fea"], c508 = design_check(resolved, fea, None)
        results = sorted(results + c508, key=lambda c: c.code)  # stable: each rule keeps its order
    report["tubes"] = {t: geometry.mesh_figures(getattr(meshes, t)) for t in TUBES}
    report["checks"] = [c.to_dict() for c in results]
    report["q_range"] = checks.q_range_to_json(resolved, sw)
    if d.extras.get("calibration"):  # the robot as built (docs/as-built.md)
        from cppr_fab.report.calibration import report_block

        report["calibration"] = report_block(d)
    from cppr_fab.model.robot import robot_from_resolved
    from cppr_fab.model.workspace import workspace

    # the pair's own workspace (a robot segment's is of that pair alone; the robot's is in its report)
    report["workspace"] = workspace(robot_from_resolved(resolved), samples=4096).to_dict(
        of="this tube pair: q over the checks' range, theta over 360 deg, no base translation")
    from cppr_fab.checks.stiffness import stiffness_summary

    # the pair's own tip stiffness (a robot segment's of that pair alone); the deflection curves only
    # for the figure that draws them (about 30 loaded solves), and not for a robot's segments, whose
    # robot report gives the robot's stiffness instead
    report["stiffness"] = stiffness_summary(resolved, curves=figures and stiffness_curves)
    tracking = tracking_points(d, tracking_qs(resolved, report["q_range"]))
    report["tracking"] = tracking_json(tracking)

    dest = out_dir / d.name
    with folder(dest) as stage:
        view_only = d.fabrication.method != "print"
        # "writing print files" stays the stage's name (tests and scripts wait for it)
        progress("writing print files (STL/3MF) for viewing only: a laser design is cut by outer.nc, inner.nc, "
                 "not printed" if view_only else "writing print files")
        labels = print_file_labels(d, bed)
        files = []

        def put(name: str, data: bytes) -> None:
            stage.write(name, data)
            files.append(name)

        for t in TUBES:
            put(f"{t}.stl", geometry.stl_bytes(posed[t], header=labels[f"{t}.stl"]))
            tube = d.outer if t == "outer" else d.inner
            report["tubes"][t]["filament"] = filament(report["tubes"][t]["volume_mm3"], tube.material.density)
            report["tubes"][t]["print_pose"] = {
                "turned_over": flips[t],
                "bridging_notches": placement.bridging_notches(d, t, flips[t]),
                "note": "print x = tube axis; backbones of the listed notches face up and print as bridges "
                        "over their cut (the other notches' backbones rest on the bed)",
            }
            report["tubes"][t]["verified"] = verified[t].to_dict()
        xml = {t: mesh_xml(getattr(meshes, t), t) for t in TUBES}
        put("assembly.3mf", threemf_bytes([(t, xml[t]) for t in TUBES], metadata=labels["assembly.3mf"]))
        nozzle = None if view_only else d.fabrication.printer.get("nozzle_mm")
        put("plate.3mf", threemf_bytes(on_plate, metadata=labels["plate.3mf"], slicer_config=slicer_settings(bed, nozzle)))
        report["plate"] = {"file": "plate.3mf", "purpose": "view" if view_only else "print",
                           "pose": layout.pose, "angle_deg": layout.angle_deg, "bed_mm": bed,
                           "room_mm": layout.room_mm, "margin_mm": MARGIN_MM, "gap_mm": GAP_MM,
                           "fits": layout.fits and layout.fits_height}
        put("design.resolved.json", dumps(d).encode("utf-8"))
        put("tracking.csv", tracking_csv(tracking).encode("utf-8"))
        if d.fabrication.method == "laser":
            progress("writing laser jobs")
            for name, data in laser_files.items():
                put(name, data)
            from cppr_fab.fabrication.laser import laser_sheet

            report["laser"] = laser_sheet(d, *plan)
            report["laser"]["verified"] = {t: v.to_dict() for t, v in laser_verified.items()}
            from cppr_fab.model.cut_conversion import flat_to_radial

            conversion = flat_to_radial(resolved)
            if conversion is not None:
                report["laser"]["flat_to_radial"] = conversion
        else:
            progress("laser jobs: not a laser design")
        report["step"] = (_write_step(d, put) if want_step(step) else
                          {"written": False, "reason": "--no-step" if step is False else "the step extra is not installed"})
        progress("writing the report")
        from cppr_fab.report.markdown import write_report

        files += write_report(stage.path, resolved, report, results, figures=figures, sw=sw, meshes=meshes,
                              write=stage.write)
        if figures:  # the interactive page (docs/report-html.md); --no-figures skips it with the PNGs
            from cppr_fab.report.html import pair_page

            put("report.html", pair_page(resolved, report, meshes))
        report["files"] = sorted(files + ["report.json"])
        text = json.dumps(_jsonable(report), indent=2, ensure_ascii=False, allow_nan=False) + "\n"
        stage.write("report.json", text.encode())
        stage.commit()
    return report, results, meshes, xml


def _write_step(d: Design, put) -> dict:
    """outer.step, inner.step and assembly.step (the ``step`` extra); report.json's ``step``."""
    from cppr_fab.fabrication import step

    shapes = {t: step.tube_shape(d, t) for t in TUBES}
    for t in TUBES:
        put(f"{t}.step", step.tube_step_bytes(d, t, shapes[t]))
    put("assembly.step", step.assembly_step_bytes(d, shapes))
    return {"written": True, "files": [f"{t}.step" for t in TUBES] + ["assembly.step"], "schema": "AP214",
            "frame": "design frame: z the tube axis, z = 0 at the outer tube's proximal end; mm",
            "model": {t: step.tube_model(d, t) for t in TUBES},
            "model_meaning": {"laser": "each cut as the radial beam removes it along the laser job's outline "
                                       "(the DXF's fillets and electropolish allowance)",
                              "print": "the print meshes' cutters (flat or radial walls) and ridges as exact solids"}}


def print_file_labels(d: Design, bed) -> dict:
    """What each STL/3MF says it is: the STL header text (ASCII, ≤ 80 characters) and the 3MF's
    ``Title``/``Description`` metadata. A laser design's meshes are for viewing only (walls of
    tenths of a millimetre, which no 0.4 mm nozzle prints); each file says so and names the job
    files that make the part."""
    bed_text = " x ".join(f"{float(v):g}" for v in bed)
    if d.fabrication.method == "print":
        return {
            "outer.stl": "cppr-fab: outer tube in its print pose (mm)",
            "inner.stl": "cppr-fab: inner tube in its print pose (mm)",
            "assembly.3mf": (("Title", f"{d.name}: the tube pair assembled"),
                             ("Description", "Both tubes in the design frame, for viewing the assembly; print from "
                                             "plate.3mf (or outer.stl and inner.stl).")),
            "plate.3mf": (("Title", f"{d.name}: print plate"),
                          ("Description", f"Both tubes in their print pose on the {bed_text} mm bed "
                                          "(fabrication.printer.bed_mm), which the file carries for PrusaSlicer: open "
                                          "it as a project to get that bed, and keep the parts where they lie.")),
        }
    why = (f"View only, not for printing: {d.name} is laser-cut from tubes with {d.outer.wall:g} mm (outer) and "
           f"{d.inner.wall:g} mm (inner) walls, too thin for a printer's nozzle; the parts are cut by outer.nc and "
           "inner.nc (flat patterns: outer.dxf, inner.dxf).")
    return {
        "outer.stl": "cppr-fab: outer tube, VIEW ONLY (laser-cut design: cut by outer.nc)",
        "inner.stl": "cppr-fab: inner tube, VIEW ONLY (laser-cut design: cut by inner.nc)",
        "assembly.3mf": (("Title", f"{d.name}: the tube pair assembled (view only)"), ("Description", why)),
        "plate.3mf": (("Title", f"{d.name}: both tubes side by side (view only)"), ("Description", why)),
    }


def _laser_plan(d: Design) -> tuple[dict, dict]:
    """Each tube's laser job and its beam paths, made once for the files and report.json's sheet."""
    from cppr_fab.fabrication.laser import laser_job

    jobs = {t: laser_job(d, t) for t in TUBES}
    return jobs, {t: jobs[t].beam_paths() for t in TUBES}


def _laser_files(d: Design, meshes, r12: bool, plan: tuple[dict, dict] | None = None) -> tuple[dict[str, bytes], dict]:
    """Every laser file of ``d`` (name → bytes, in writing order) and each tube's read-back of them
    against its design-frame mesh (C611: :func:`cppr_fab.fabrication.laser_verify.verify_laser_files`);
    ``plan``: :func:`_laser_plan` of ``d`` when the caller has it."""
    from cppr_fab.fabrication import laser
    from cppr_fab.fabrication.laser_verify import verify_laser_files

    jobs, paths = plan if plan is not None else _laser_plan(d)
    files, verified = {}, {}
    for t in TUBES:
        mine = {f"{t}.dxf": laser.job_dxf_bytes(jobs[t])}
        if r12:
            mine[f"{t}.r12.dxf"] = laser.job_dxf_bytes(jobs[t], r12=True)
        mine[f"{t}.nc"] = laser.job_gcode_text(jobs[t], paths[t]).encode("utf-8")
        files.update(mine)
        verified[t] = verify_laser_files(d, t, getattr(meshes, t), mine)
    return files, verified


def _jsonable(x):
    """Plain JSON types (numpy scalars and arrays → floats and lists), recursively."""
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    return x

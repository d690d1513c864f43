"""``cppr-fab build`` of a multi-segment robot: every tube's files plus the robot's own.

DIR/<name>/ holds one folder per segment, written by the single-segment pipeline
(:func:`build._build_into`: meshes, STL, the pair's 3MF, DXF and G-code, report) with the
segment's transmission notches cut into its tubes, and at the top: ``assembly.3mf`` with all
four (2m) tubes in the home pose (straight, in the robot base frame), ``report.json`` (segments,
transmissions, coupling, cross-segment checks, workspace), ``report.md`` and the workspace and
pose figures. Everything is staged and swapped in at once, like a single-segment build.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Callable

import numpy as np

from cppr_fab.app.as_built_output import json_block
from cppr_fab.app.build import BuildResult, _build_into, _jsonable
from cppr_fab.app.output import PlainFolder, StagingFolder
from cppr_fab.app.prepare import validate_resolved
from cppr_fab.model.robot import ResolvedRobot, Robot, coupling_report, resolve_robot, transmission_strain
from cppr_fab.report.check_lines import build_summary, counts, problem_lines, summary

TUBES = ("outer", "inner")


def with_transmission(rr: ResolvedRobot) -> ResolvedRobot:
    """Each segment's design carrying its transmission pattern (``extras["transmission"]``) for
    the mesh and laser builders."""
    segs = []
    for s in rr.segments:
        if s.pattern is not None:
            d = dataclasses.replace(s.design, extras={**s.design.extras, "transmission": s.pattern})
            s = dataclasses.replace(s, resolved=dataclasses.replace(s.resolved, design=d))
        segs.append(s)
    return dataclasses.replace(rr, segments=tuple(segs))


def robot_report(rr: ResolvedRobot, workspace: dict, cross: list, seg_checks: list[list[dict]] | None = None) -> dict:
    """report.json of the robot (mm, N, deg in ``_deg`` keys). ``seg_checks``: each segment's check
    dicts (its own report.json's), counted per segment and, with the cross-segment ones, in all."""
    coupling = coupling_report(rr)
    segs = []
    for k, s in enumerate(rr.segments):
        row = {"index": k + 1, "name": s.design.name, "folder": s.design.name,
               "base_length": s.design.base_length, "bend_region_mm": [s.bend_start, s.bend_end],
               "tip_length": s.design.tip_length, "q_range_mm": list(s.q_range),
               "q_design": s.resolved.q, "tau_design_N": s.resolved.tau, "strain_design_limit": s.design.strain_design,
               "coupling": coupling[k]}
        if seg_checks is not None:
            row["check_counts"] = counts(c["status"] for c in seg_checks[k])
        row.update(json_block(s.design))  # the segment as built (docs/as-built.md), when it has a block
        p = s.pattern
        if p is not None:
            eo, ei = transmission_strain(rr, k)
            row["transmission"] = {
                "s_start": p.s_start, "s_end": p.s_end, "notches": p.n, "h": p.h, "gap": p.gap,
                "step_deg": float(np.degrees(p.step)), "g_outer": p.g_outer, "g_inner": p.g_inner, "cut": p.cut,
                "decided_by": {"outer": s.pattern_rule[0], "inner": s.pattern_rule[1]},
                "peak_strain": {"outer": eo, "inner": ei},
            }
        segs.append(row)
    inner = rr.segments[-1].design.inner.section
    out = {"format": 1, "name": rr.robot.name, "kind": "robot", "segments": segs,
           "lumen_mm": 2 * inner.inner_half_extent, "lumen_min_mm": rr.robot.lumen_min,
           "z0_range_mm": None if rr.robot.z0_range is None else list(rr.robot.z0_range),
           "workspace": workspace, "checks": [c.to_dict() for c in cross]}
    if seg_checks is not None:
        out["check_counts"] = counts(c["status"] for cs in seg_checks + [out["checks"]] for c in cs)
    return out


def _markdown(rep: dict, seg_reports: list[dict], figures: bool) -> str:
    lines = [f"# {rep['name']}: {len(rep['segments'])}-segment robot", ""]
    every = [(k + 1, c) for k, sr in enumerate(seg_reports) for c in sr["checks"]] + [(_label(c), c) for c in rep["checks"]]
    found = problem_lines(every)
    lines += [f"Checks of every segment and across them: {build_summary(c for _, c in every)}"
              + (":" if found else "."), ""]
    lines += [f"- {_md(ln)}" for ln in sorted(found, key=lambda ln: not ln.startswith("FAIL"))] + ([""] if found else [])
    lines += [f"As built (calibration block, docs/as-built.md): segment {s['index']}: {s['calibration']['terms']}."
              for s in rep["segments"] if "calibration" in s] + [""] * any("calibration" in s for s in rep["segments"])
    lines += [f"Open lumen {rep['lumen_mm']:.4g} mm" + (f" (required ≥ {rep['lumen_min_mm']:.4g} mm)"
                                                        if rep["lumen_min_mm"] is not None else "") + ".", ""]
    lines += ["| segment | folder | bend region mm | q range mm | τ at design N | transmission | share of stiffness |",
              "|---|---|---|---|---|---|---|"]
    for s in rep["segments"]:
        t = s.get("transmission")
        tx = "—" if t is None else (f"{t['notches']} × 2 cuts, h {t['h']:.3g} mm, gap {t['gap']:.3g} mm, "
                                    f"g {t['g_outer']:.4g}/{t['g_inner']:.4g} mm, strain "
                                    f"{100 * t['peak_strain']['outer']:.3g}/{100 * t['peak_strain']['inner']:.3g} %")
        c = s["coupling"]
        share = "—" if not c["share_max"] else (f"{100 * c['share_min']:.3g}–{100 * c['share_max']:.3g} % "
                                                f"(τ +{100 * c['tau_increase_share']:.3g} % at the same q; κ "
                                                f"−{100 * c['kappa_loss_same_tau']:.3g} % at the same τ)")
        lines.append(f"| {s['index']} | [{s['folder']}]({s['folder']}/report.md) | {s['bend_region_mm'][0]:.4g}–"
                     f"{s['bend_region_mm'][1]:.4g} | {s['q_range_mm'][0]:.4g} … {s['q_range_mm'][1]:.4g} | "
                     f"{s['tau_design_N']:.4g} | {tx} | {share} |")
    w = rep["workspace"]
    lo, hi = w["extents_mm"]["min"], w["extents_mm"]["max"]
    lines += ["", "## Workspace", "",
              f"{w['samples']} joint sets over the joint ranges. Extents x {lo[0]:.4g}…{hi[0]:.4g}, y {lo[1]:.4g}…"
              f"{hi[1]:.4g}, z {lo[2]:.4g}…{hi[2]:.4g} mm. Reachable volume ≈ {w['volume_mm3']['voxel']:.4g} mm³ "
              f"(voxels of {w['volume_mm3']['voxel_mm']:.3g} mm; convex hull {w['volume_mm3']['convex_hull']:.4g} mm³). "
              f"Tip directions within {w['tip_direction_cone_half_angle_deg']:.4g}° of the base axis.", ""]
    k = rep.get("stiffness")
    if k:
        soft, at = k["softest_N_mm"], k["softest_at"]
        lines += ["## Tip stiffness over the workspace", "",
                  f"Softest principal tip stiffness at {len(k['samples'])} of the workspace's joint sets ({k['model']}): "
                  f"{soft['min']:.4g} … {soft['max']:.4g} N/mm (median {soft['median']:.4g}); the softest at z0 = "
                  f"{at['z0_mm']:.4g} mm, q = " + ", ".join(f"{v:.4g}" for v in at["q_mm"]) + " mm, θ = "
                  + ", ".join(f"{math.degrees(v):.4g}" for v in at["theta_rad"]) + "°, along ["
                  + ", ".join(f"{v:.3f}" for v in at["softest_direction"]) + "]. Every sample is in report.json "
                  "(`stiffness`); `cppr-fab stiffness DESIGN --joints FILE` gives the full 6 × 6 compliance.", ""]
    lines += _loads_md(rep.get("loads"))
    if figures:
        lines += ["![workspace](fig_robot_workspace.png)", "", "![poses](fig_robot_poses.png)", ""]
    else:
        lines += ["(figures skipped: --no-figures)", ""]
    lines += ["## Checks across segments", "", "| status | code | rule | message |", "|---|---|---|---|"]
    for c in rep["checks"]:
        if not c["code"].startswith("C80"):  # the load cases' own table has those
            lines.append(f"| {c['status'].upper()} | {c['code']} | {c['name']} | {c['message']} |")
    lines += ["", "Each segment's notch table and checks are in its folder's report.md."]
    for k, sr in enumerate(seg_reports):
        lines.append(f"- segment {k + 1}: {len(sr['notches'])} notches; checks {summary(c['status'] for c in sr['checks'])}")
    return "\n".join(lines) + "\n"


def _label(c):
    from cppr_fab.checks.robot_load_cases import label

    return label(c)


def loads_report(rr: ResolvedRobot, samples, found) -> dict:
    """report.json ``loads``: the file's load cases and requirements, the joint samples they were
    checked at (docs/loads.md, "Robot files") and the C80x results (also in ``checks``)."""
    from cppr_fab.checks.loads import CHECK_K

    ex = rr.robot.extras
    return {"cases": ex.get("loads_spec", []), "requirements": ex.get("requirements", {}),
            "frame": "robot base: origin at segment 1's outer tube's proximal end at z0 = 0, z the base axis",
            "model": "nonlinear robot statics (model.robot_response), every notch by its segment's limits",
            "elements_per_notch": CHECK_K,
            "samples": [{"z0_mm": z0, "q_mm": [float(v) for v in q], "theta_rad": [float(v) for v in th]}
                        for z0, q, th in samples],
            "checks": [c.to_dict() for c in found]}


def _loads_md(ld: dict | None) -> list[str]:
    if not ld:
        return []
    out = ["## Load cases", "", f"{len(ld['cases'])} load case(s) (robot base frame) at {len(ld['samples'])} of the "
           "workspace's joint sets (the stiffness section's), solved by the nonlinear robot statics; each result is "
           "the worst over the samples, segments and notches (docs/loads.md).", "",
           "| status | code | where | message |", "|---|---|---|---|"]
    for c in ld["checks"]:
        at = _label(c)
        where = "robot" if at == "robot" else f"segment {at}" + (f" notch {c['notch']}" if c["notch"] else "")
        out.append(f"| {c['status'].upper()} | {c['code']} | {where} | {c['message']} |")
    return out + [""]


def _md(text: str) -> str:
    """A check line as a markdown code span: shown as ``check`` prints it, nothing read as formatting."""
    return "`" + text.replace("`", "'") + "`"


def build_robot(robot: Robot, out_dir: Path, *, progress: Callable[[str], None] = lambda m: None,
                r12: bool = False, figures: bool = True, workspace_samples: int = 8192,
                step: bool | None = None) -> BuildResult:
    """Write every file of a multi-segment robot into ``out_dir / robot.name`` (``step`` as in
    :func:`cppr_fab.app.build.build`: each segment's folder gets its STEP solids)."""
    from cppr_fab.checks.robot import cross_checks
    from cppr_fab.fabrication.threemf import threemf_bytes
    from cppr_fab.model.workspace import workspace

    progress("designing the segments and their transmissions")
    rr = with_transmission(resolve_robot(robot))
    for s in rr.segments:
        validate_resolved(s.resolved)
    cross = cross_checks(rr)
    w = workspace(rr, samples=workspace_samples)
    loaded = None
    if "loads" in rr.robot.extras or "requirements" in rr.robot.extras:  # before anything is written
        from cppr_fab.checks import robot_load_cases as rlc

        progress("the load cases at the workspace samples")
        samples = rlc.samples_of(w.joints)
        found = rlc.run(rr, samples)
        cross += found
        loaded = loads_report(rr, samples, found)
    failures = []
    dest = out_dir / robot.name
    with StagingFolder(dest) as stage:
        files, seg_reports, meshes, rows, tube_meshes = [], [], [], [], []
        for k, s in enumerate(rr.segments):
            progress(f"segment {k + 1}: meshes, laser files and report")
            rep, results, m, xml = _build_into(s.resolved, stage.path, lambda _m: None, r12, figures, folder=PlainFolder,
                                          step=step, stiffness_curves=False)
            seg_reports.append(rep)
            rows += [(k + 1, c.to_dict()) for c in results]
            meshes += [(f"seg{k + 1}_{t}", xml[t]) for t in TUBES]
            tube_meshes.append(m)
            files += [f"{s.design.name}/{f}" for f in rep["files"]]
            failures += [f"segment {k + 1}: {c.code} {c.name}" + (f" notch {c.notch}" if c.notch else "") +
                         f": {c.message}" for c in results if c.status == "fail"]
        failures += [(f"segment {c_at}: " if c_at != "robot" else "") + f"{c.code} {c.name}" +
                     (f" notch {c.notch}" if c.notch else "") + f": {c.message}"
                     for c, c_at in ((c, _label(c)) for c in cross) if c.status == "fail"]
        progress("writing the robot's assembly and report")
        stage.write("assembly.3mf", threemf_bytes(meshes))
        files.append("assembly.3mf")
        rep = robot_report(rr, w.to_dict(of="the robot: every q_k over its checks' range, every theta_k over 360 deg, z0 over "
                                               "actuation.z0_range when given"), cross,
                           [sr["checks"] for sr in seg_reports])
        from cppr_fab.checks.stiffness import robot_stiffness_summary

        rep["stiffness"] = robot_stiffness_summary(rr, w.joints)
        if loaded is not None:
            rep["loads"] = loaded
        if figures:
            from cppr_fab.report.robot_figures import poses_png, workspace_png

            stage.write("fig_robot_workspace.png", workspace_png(rr, w))
            stage.write("fig_robot_poses.png", poses_png(rr))
            files += ["fig_robot_workspace.png", "fig_robot_poses.png"]
            from cppr_fab.report.html import robot_page

            stage.write("report.html", robot_page(rr, rep, seg_reports, tube_meshes, w.tips))
            files.append("report.html")
        stage.write("report.md", _markdown(rep, seg_reports, figures).encode("utf-8"))
        files.append("report.md")
        rep["files"] = sorted(files + ["report.json"])
        text = json.dumps(_jsonable(rep), indent=2, ensure_ascii=False, allow_nan=False) + "\n"
        stage.write("report.json", text.encode())
        stage.commit()
    rows += [(_label(c), c.to_dict()) for c in cross]
    return BuildResult(folder=dest, files=rep["files"], failures=failures, report=rep, checks=tuple(rows))

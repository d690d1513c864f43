"""The human report: ``report.md`` and its PNG figures, written into a target folder.

:func:`report_markdown` only formats (a pure function of the design, the report.json dict and the
check results); :func:`write_report` renders the figures (:mod:`cppr_fab.report.figures`, matplotlib loaded
only then) and writes everything. Every link in report.md is relative and points to a file written
beside it. Output is byte-identical run to run (no dates, fixed number formats, fixed order).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Callable, Sequence

from cppr_fab.model import mechanics as mech
from cppr_fab.checks import RULES, STATUSES, Check, Sweep, exit_status, q_range_to_json, sweep, utilisation
from cppr_fab.model.design import Resolved
from cppr_fab.report.fea_figures import fea_section
from cppr_fab.report.print_sheet import print_section

__all__ = ["FIGURES", "write_report", "report_markdown"]

#: figure file → (title, caption), in report order
FIGURES: dict[str, tuple[str, str]] = {
    "fig_shapes.png": ("Actuated shapes", "Centreline at several q from q_min to q_max (blue: push, red: pull), with "
                       "notch bases (dots), the tip (squares) and the desired curve (dashed) when known. Pushing keeps "
                       "notch 1 straight, so the two halves are not mirror images."),
    "fig_workspace.png": ("Workspace", "Left: tip positions over the actuation range with tip-heading arrows. Middle "
                          "and right: the volume swept when the planar shapes are rotated about the base axis "
                          "(paper Fig. 4), as an r–z section (to scale) and as the rotated tip surface, coloured by "
                          "q (colour bar)."),
    "fig_strain.png": ("Strain over the range", "Peak edge strain of every notch against q, coloured by notch "
                       "(colour bar; up to 20 notches, each line's number at its ends), with the design limit ε_FS (dashed) and "
                       "the material limit ε_max (solid); a limit far above the curves is named in the legend only."),
    "fig_sections.png": ("Notched sections", "Outer (blue) and inner (orange) notched sections to scale, concentric, "
                         "in the design frame, with their neutral axes and the moment arm d; dotted: the uncut tubes."),
    "fig_pattern.png": ("Notch pattern", "Each tube unwrapped at its outer surface: axial position z against the "
                        "position along the perimeter (from +x); each cut is centred opposite its backbone."),
}


def _f(x, digits: int = 4) -> str:
    """A table number: ``digits`` significant figures; — for missing."""
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, (int,)) and not isinstance(x, bool):
        return str(x)
    x = float(x)
    if not math.isfinite(x):
        return "—"
    return f"{x:.{digits}g}"


def _pct(x) -> str:
    return "—" if x is None else f"{100 * float(x):.3g} %"


def _cell(text) -> str:
    """Markdown table cell: pipes escaped, one line."""
    return str(text).replace("|", "\\|").replace("\n", " ")


def _table(header: Sequence[str], rows: Sequence[Sequence]) -> list[str]:
    out = ["| " + " | ".join(_cell(h) for h in header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return out


def _status(s: str) -> str:
    return {"fail": "**FAIL**", "warn": "warn", "pass": "pass"}[s]


def _notch_rows(resolved: Resolved) -> list[dict]:
    """The per-notch fields report.md shows, computed when the report dict has none."""
    d = resolved.design
    p = mech.notch_pairs(d)
    z = d.notches.z_bases(d.base_length)
    peak = resolved.strain.max(axis=1)
    return [{"index": j + 1, "z_base": z[j], "h": r.h, "c": d.notches.c, "g_outer": r.g_outer, "g_inner": r.g_inner,
             "phi_outer": r.phi_outer, "phi_inner": r.phi_inner, "gamma_outer": float(p.gamma_o[j]),
             "gamma_inner": float(p.gamma_i[j]), "d": float(p.d[j]), "I_outer": float(p.I_o[j]),
             "I_inner": float(p.I_i[j]), "kappa_design": float(resolved.kappa[j]), "strain_design": float(peak[j])}
            for j, r in enumerate(d.notches.rows)]


def _phi(v) -> str:
    if v is None:
        return "—"
    return "π" if abs(math.cos(float(v)) + 1) < 1e-9 else ("0" if abs(math.cos(float(v)) - 1) < 1e-9 else _f(v))


def _strain_cell(v) -> str:
    if isinstance(v, (list, tuple)):
        return _pct(max(v)) if v else "—"
    return _pct(v)


def report_markdown(resolved: Resolved, report: dict, checks: Sequence[Check], figures: Sequence[str],
                    sw: Sweep | None = None, parts: str | None = None) -> str:
    """report.md as text. ``figures`` are the figure files (relative names) to embed; none means
    the build skipped them, which the text says."""
    d = resolved.design
    sw = sweep(resolved) if sw is None else sw
    qr = report.get("q_range") or q_range_to_json(resolved, sw)
    name = report.get("name", d.name)
    L: list[str] = [f"# CPPR design report: {name}", ""]
    if d.extras.get("description"):
        L += [str(d.extras["description"]), ""]
    n_fail = sum(c.status == "fail" for c in checks)
    n_warn = sum(c.status == "warn" for c in checks)
    verdict = (f"**{n_fail} check(s) fail** — exit status {exit_status(checks)}" if n_fail else
               f"no check fails ({n_warn} warning(s)) — exit status 0")
    L += [f"Checks: {verdict}. Units: mm, N, MPa; curvature 1/mm; angles in rad unless marked.", ""]

    # ---------------------------------------------------------------- summary
    sec = d.outer.section
    shape = sec.shape + (f" (OD across {sec.hexagon_od})" if sec.shape == "hexagon" else "")
    rows = [("name", name), ("section", shape),
            ("fabrication", f"{d.fabrication.method}, {d.cut} cut")]
    for tube, t in (("outer tube", d.outer), ("inner tube", d.inner)):
        rows.append((tube, f"OD {_f(t.od)} mm, wall {_f(t.wall)} mm, {t.material.name}"))
    mats = {}
    for t in (d.outer, d.inner):
        mats.setdefault(t.material.name, t.material)
    for m in mats.values():
        rows.append((f"material {m.name}", f"E = {_f(m.E / 1000)} GPa, ε_max = {_pct(m.strain_max)}"
                     + (f" — {m.source}" if m.source else "")))
    rows += [
        ("design strain ε_FS", _pct(d.strain_design)),
        ("design point", f"q = {_f(report.get('q_design', resolved.q))} mm, τ = "
                         f"{_f(report.get('tau_design_N', resolved.tau))} N, benchmark notch {resolved.benchmark + 1}"
                         + _outside_range(report.get('q_design', resolved.q), qr)),
        ("actuation range", f"q ∈ [{_f(qr['q_min'])}, {_f(qr['q_max'])}] mm (q_min: "
                            f"{qr.get('q_min_source', '—')}; q_max: {qr.get('q_max_source', '—')})"),
        ("notches", f"n = {d.notches.n}, c = {_f(d.notches.c)} mm"),
        ("lengths", f"outer {_f(d.outer_length)} mm, inner {_f(d.inner_length)} mm (base {_f(d.base_length)}, tip "
                    f"{_f(d.tip_length)}, inner extension {_f(d.inner_extension)})"),
    ]
    fit = report.get("target_fit")
    if fit:
        rows.append(("fit to the desired curve", f"segment ends within {_f(fit['max_position_error_mm'])} mm "
                     f"({_pct(fit['max_position_error_share_of_length'])} of L = {_f(fit['length_mm'])} mm); tip angle "
                     f"{_f(fit['tip_angle_design_deg'], 5)}° vs desired {_f(fit['tip_angle_desired_deg'], 5)}°"))
    ends = qr.get("ends") or {}
    for key, label in (("min", "tip at q_min (base frame)"), ("max", "tip at q_max (base frame)")):
        e = ends.get(key)
        if e:
            rows.append((label, f"x = {_f(e['tip_x'])} mm, z = {_f(e['tip_z'])} mm, θ = "
                                f"{_f(math.degrees(e['tip_theta']), 5)}°, τ = {_f(e['tau_N'])} N"))
    meshes = report.get("tubes") or {}
    for tube, info in sorted(meshes.items(), key=lambda kv: (kv[0] != "outer", kv[0])):
        rows.append((f"{tube} mesh", f"{info.get('triangles', '—')} triangles, {_f(info.get('volume_mm3'))} mm³, "
                                     f"watertight: {_f(info.get('watertight'))}"))
    st = report.get("step")
    if st is not None:
        rows.append(("STEP solids", "outer.step, inner.step, assembly.step: exact B-rep (AP214, mm, design frame); "
                     + ("cuts as the laser removes them" if "laser" in st.get("model", {}).values() else
                        "the print model's cuts and ridges") if st.get("written") else
                     ("not written (--no-step)" if st.get("reason") == "--no-step" else
                      "not written: install cppr-fab[step] (pip install -e '.[step]')")))
    cal = report.get("calibration")
    if cal:
        rows.append(("as built (calibration block)", f"{cal['terms']}" + (f" — {cal['block']['source']}"
                                                                         if cal["block"].get("source") else "")))
    L += ["## Summary", ""] + _table(("", ""), rows) + [""]
    for note in qr.get("notes", []):
        L += [f"> Note: {note}", ""]

    # ---------------------------------------------------------------- checks
    L += ["## Checks", ""]
    order = {s: k for k, s in enumerate(STATUSES)}
    findings = sorted((c for c in checks if c.status != "pass"),
                      key=lambda c: (order[c.status], c.code, c.notch or 0))
    if findings:
        L += ["### Findings (failures first)", ""]
        L += _table(("status", "code", "name", "notch", "value", "limit", "message"),
                    [(_status(c.status), c.code, c.name, _f(c.notch), _f(c.value), _f(c.limit), c.message)
                     for c in findings]) + [""]
    else:
        L += [f"All {len(checks)} checks pass.", ""]
    L += ["### Every rule", "", "One row per rule: its worst status and, among those results, the one closest to "
          "its limit.", ""]
    by_code: dict[str, list[Check]] = {}
    for c in checks:
        by_code.setdefault(c.code, []).append(c)
    rule_rows = []
    for code in sorted(by_code, key=lambda k: (min(order[c.status] for c in by_code[k]), k)):
        cs = by_code[code]
        worst = min(cs, key=lambda c: (order[c.status], -(utilisation(c) or 0.0), c.notch or 0))
        counts = ", ".join(f"{sum(c.status == s for c in cs)} {s}" for s in STATUSES if any(c.status == s for c in cs))
        rule_rows.append((_status(worst.status), code, worst.name, counts, _f(worst.notch), _f(worst.value),
                          _f(worst.limit), worst.message))
    L += _table(("status", "code", "name", "results", "notch", "value", "limit", "governing result"),
                rule_rows) + [""]
    L += ["Rules:", ""]
    L += [f"- `{code}` {name}: {rule}" for code, (name, rule) in RULES.items() if code in by_code] + [""]
    L += ["<details><summary>All results</summary>", ""]
    L += _table(("status", "code", "name", "notch", "value", "limit", "message"),
                [(_status(c.status), c.code, c.name, _f(c.notch), _f(c.value), _f(c.limit), c.message)
                 for c in checks]) + ["", "</details>", ""]

    # ---------------------------------------------------------------- notch table
    notches = report.get("notches") or _notch_rows(resolved)
    L += ["## Notch table", "", "z_base in the design frame (0 = outer tube base); γ signed offsets (eq 1); "
          "strain = peak edge strain at the design point.", ""]
    L += _table(("j", "z_base", "h", "c", "g_o", "g_i", "φ_o", "φ_i", "γ_o", "γ_i", "d", "I_o (mm⁴)", "I_i (mm⁴)",
                 "κ design (1/mm)", "strain"),
                [(r.get("index"), _f(r.get("z_base")), _f(r.get("h")), _f(r.get("c")), _f(r.get("g_outer")),
                  _f(r.get("g_inner")), _phi(r.get("phi_outer")), _phi(r.get("phi_inner")), _f(r.get("gamma_outer")),
                  _f(r.get("gamma_inner")), _f(r.get("d")), _f(r.get("I_outer")), _f(r.get("I_inner")),
                  _f(r.get("kappa_design")), _strain_cell(r.get("strain_design"))) for r in notches]) + [""]

    L += print_section(report, parts)  # parts: the picture of the parts (report/parts.py), when drawn
    L += _laser_section(report.get("laser"))
    L += fea_section(report.get("fea"), [c for c in checks if c.code == "C508"])

    from cppr_fab.report.stiffness import FIGURE as STIFFNESS, stiffness_markdown

    if report.get("stiffness"):
        L += stiffness_markdown(report["stiffness"], STIFFNESS if STIFFNESS in figures else None)

    # ---------------------------------------------------------------- figures
    L += ["## Figures", ""]
    if figures:
        L += ["`report.html` beside this file shows the tubes in 3D, bent by a q slider, with the notch table and "
              "every check (open it in a browser; it works offline).", ""]
    if not figures:
        L += ["Figures were skipped for this build (`cppr-fab build --no-figures`).", ""]
    for fname in (f for f in figures if f != STIFFNESS):  # the stiffness figure sits in its section
        title, caption = FIGURES.get(fname, (fname, ""))
        L += [f"### {title}", "", f"![{title}]({fname})", "", caption, ""]

    # ---------------------------------------------------------------- method notes
    L += [
        "## How the checks are computed", "",
        f"- Strain, buckling and closure use {int(qr.get('samples', sw.q.size))} equilibria over "
        f"q ∈ [{_f(sw.q_lo)}, {_f(sw.q_hi)}] mm (one vectorised solve; pushing keeps notch 1 straight).",
        "- Buckling is judged by Euler's pinned–pinned h_cr = π√(E·I_min/τ); the paper's printed √(π·E·I/τ) "
        "(stricter by √π) is shown beside it and gives a warning only. Without a yield stress the compressive "
        "limit is E·ε_max.",
        "- Notch closure: the two end faces of a notch turn about the centre of curvature, so the gap at distance s "
        "from the tube's neutral axis is h(1 − κ·s); it first closes at the tube's uncut surface on the cut side, "
        "at κ_tube = 1/(γ̄ + e), i.e. centreline |κ| = 1/e (2/OD for a circle).",
        "- Clearance is the true minimum gap between the concentric outlines; its curvature loss is estimated as "
        "δ/(|d| + δ).",
        "",
    ]
    return "\n".join(L)


def _laser_section(laser: dict | None) -> list[str]:
    """The laser-job sheet (settings, per-tube notch cuts) and the flat-to-radial comparison."""
    if not laser:
        return []
    L = ["## Laser job", "", f"Cut: {laser.get('cut')}; g = {laser.get('g_meaning')}. Frame: {laser.get('frame')}.", ""]
    settings = laser.get("settings") or {}
    L += ["### Machine settings", ""] + _table(("setting", "value"), sorted(settings.items())) + [""]
    for tube, t in (laser.get("tubes") or {}).items():
        L += [f"### {tube} tube: {_f(t.get('length_mm'))} mm long, unwrapped at OD {_f(t.get('od_mm'))} mm "
              f"(circumference {_f(t.get('circumference_mm'))} mm); {t.get('pierces')} pierces, "
              f"{_f(t.get('cut_length_mm'))} mm of cut, about {_f(t.get('beam_on_time_s'), 3)} s beam-on", ""]
        L += _table(("notch", "axial start (mm)", "length (mm)", "removed arc (mm)", "centre angle (°)", "crosses seam"),
                    [(n.get("index"), _f(n.get("x_start")), _f(n.get("length")), _f(n.get("arc_removed")),
                      _f(n.get("centre_angle_deg")), "yes" if n.get("crosses_seam") else "no")
                     for n in t.get("notches", [])]) + [""]
    conv = laser.get("flat_to_radial")
    if conv:
        L += ["### What laser-cutting this flat-cut table costs", "",
              "A laser cuts radial walls through the arc where each flat cut meets the outer surface; the walls keep "
              "more material, so the pair is stiffer and strains differently.", ""]
        L += _table(("notch", "g_o flat", "arc_o", "γ̄_o flat", "γ̄_o radial", "I_o flat", "I_o radial",
                     "g_i flat", "arc_i", "γ̄_i flat", "γ̄_i radial", "I_i flat", "I_i radial"),
                    [(n["index"], _f(n["g_outer_flat"]), _f(n["arc_outer"]), _f(n["gamma_outer_flat"]),
                      _f(n["gamma_outer_radial"]), _f(n["I_outer_flat"]), _f(n["I_outer_radial"]),
                      _f(n["g_inner_flat"]), _f(n["arc_inner"]), _f(n["gamma_inner_flat"]),
                      _f(n["gamma_inner_radial"]), _f(n["I_inner_flat"]), _f(n["I_inner_radial"]))
                     for n in conv["notches"]]) + [""]
        L += [f"- q_design (pull to ε_FS): flat {_f(conv['q_design_flat_mm'])} mm → radial "
              f"{_f(conv['q_design_radial_mm'])} mm (change {_f(conv['q_design_change_mm'])} mm)",
              f"- peak strain at the flat table's q_design: flat {_pct(conv['peak_strain_flat_at_q_design'])} → "
              f"radial {_pct(conv['peak_strain_radial_at_q_design'])}",
              f"- tip angle change at that q: {_f(conv['tip_angle_change_deg'], 3)}°", ""]
    return L


def _outside_range(q: float, qr: dict) -> str:
    """A note when the design point (where the model's own table reaches ε_FS) lies outside the
    actuation range the checks settled on (e.g. a laser's radial walls reach ε_FS sooner: C609)."""
    lo, hi = qr.get("q_min"), qr.get("q_max")
    if lo is None or hi is None or lo <= q <= hi:
        return ""
    return (f" — outside the actuation range [{_f(lo)}, {_f(hi)}] mm, which the checks limit: "
            "actuate within the range, not to this point")


def write_report(folder: Path, resolved: Resolved, report: dict, checks: Sequence[Check],
                 figures: bool = True, sw: Sweep | None = None, meshes=None,
                 write: Callable[[str, bytes], object] | None = None) -> list[str]:
    """Write report.md and, unless ``figures`` is False, the PNG figures into ``folder``; returns
    the relative names written. The figures are rendered here (matplotlib is imported only then);
    ``meshes``: the build's tube meshes (design frame), which the parts picture may draw.
    ``write(name, data)``: how a file is written (a build's staging folder, which names the file
    the user asked for on an error); by default straight into ``folder``."""
    if write is None:
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)

        def write(name: str, data: bytes) -> None:
            (folder / name).write_bytes(data)

    sw = sweep(resolved) if sw is None else sw
    figs: dict[str, bytes] = {}
    if figures:
        from cppr_fab.report import figures as plots

        from cppr_fab.report.parts import FIGURE, figure_parts

        figs = plots.all_figures(resolved, sw)
        write(FIGURE, figure_parts(resolved.design, meshes))
        if "deflection" in report.get("stiffness", {}):
            from cppr_fab.report.stiffness import FIGURE as STIFF, stiffness_png

            figs[STIFF] = stiffness_png(report["stiffness"])
    for fname, data in figs.items():
        write(fname, data)
    parts = "fig_parts.png" if figures else None
    text = report_markdown(resolved, report, checks, list(figs), sw, parts=parts)
    write("report.md", text.encode("utf-8"))
    return ["report.md", *figs, *([parts] if parts else [])]

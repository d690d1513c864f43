"""report.html: one self-contained page to turn the parts and drag the actuation (docs/report-html.md).

The page embeds everything it runs: three.js r171 (MIT, ``vendor/``: ~0.74 MB, against plotly.js's
4.6 MB), the viewer (``viewer.js``), the tube meshes decimated for the page, the slider tables of
:mod:`cppr_fab.report.html_kinematics` and the notch and check tables (static HTML). It fetches
nothing: the modules are loaded from blob: URLs made from the page's own text. Deterministic: the
same design gives the same bytes.
"""

from __future__ import annotations

import base64
import html
import json
import re
from importlib import resources

import numpy as np

from cppr_fab.report.check_lines import summary
from cppr_fab.report.html_kinematics import pair_grid, robot_grid

#: the most triangles one tube gets on the page; fewer are kept exact
PAGE_FACES = 12000
THREE_VERSION = "r171 (npm three@0.171.0)"


def _vendor(name: str) -> str:
    return resources.files("cppr_fab.report").joinpath(name).read_text("utf-8")


def decimate(vertices: np.ndarray, faces: np.ndarray, max_faces: int = PAGE_FACES) -> tuple[np.ndarray, np.ndarray, str]:
    """(vertices, faces, how) of a tube for the page: exact when it has ≤ ``max_faces`` triangles,
    else quadric edge-collapse decimation (fast-simplification, the ``html`` extra) to about that
    many; without the extra the exact mesh is embedded and ``how`` says so."""
    v, f = np.asarray(vertices, np.float32), np.asarray(faces, np.int32)
    if len(f) <= max_faces:
        return v, f, "exact"
    try:
        import fast_simplification
    except ImportError:
        return v, f, "exact (install the html extra, fast-simplification, to decimate)"
    v2, f2 = fast_simplification.simplify(v, f, target_reduction=1.0 - max_faces / len(f))
    return np.asarray(v2, np.float32), np.asarray(f2, np.int32), f"decimated from {len(f)} triangles (quadric edge collapse)"


def split_at_planes(vertices: np.ndarray, faces: np.ndarray, planes) -> tuple[np.ndarray, np.ndarray]:
    """The mesh with every triangle that crosses a plane z = const (mm) cut there (trimesh's
    ``slice_faces_plane``, both sides kept). The page bends the tubes by moving vertices, so a
    triangle must not span a notch's base or end: a long facet of an uncut strip would stay flat
    across the bends. Within one notch the straight chord departs from the bent surface by at most
    h² κ / 8 (0.05 mm at h = 2.2 mm, κ = 0.08 1/mm)."""
    from trimesh.intersections import slice_faces_plane

    v, f = np.asarray(vertices, np.float64), np.asarray(faces, np.int64)
    zf = v[f][:, :, 2]
    lo, hi = zf.min(axis=1), zf.max(axis=1)  # each face's z extent, kept up to date below
    for z0 in planes:
        cross = (lo < z0 - 1e-9) & (hi > z0 + 1e-9)
        if not cross.any():
            continue
        used, sub = np.unique(f[cross], return_inverse=True)
        sv, sub = v[used], sub.reshape(-1, 3)
        parts_v, parts_f, base = [v], [f[~cross]], len(v)
        parts_lo, parts_hi = [lo[~cross]], [hi[~cross]]
        for sign in (1.0, -1.0):
            nv, nf = slice_faces_plane(sv, sub, np.array([0.0, 0.0, sign]), np.array([0.0, 0.0, z0]))[:2]
            nz = np.asarray(nv)[np.asarray(nf)][:, :, 2]
            parts_v.append(nv)
            parts_f.append(np.asarray(nf, np.int64) + base)
            parts_lo.append(nz.min(axis=1))
            parts_hi.append(nz.max(axis=1))
            base += len(nv)
        v, f = np.concatenate(parts_v), np.concatenate(parts_f)
        lo, hi = np.concatenate(parts_lo), np.concatenate(parts_hi)
    used, f = np.unique(f, return_inverse=True)
    return v[used], f.reshape(-1, 3)


def _b64(a: np.ndarray, dtype) -> str:
    return base64.b64encode(np.ascontiguousarray(a, dtype=dtype).tobytes()).decode("ascii")


def _mesh_entry(name: str, mesh, segment: int, tube: str, planes) -> dict:
    import trimesh

    v, f, how = decimate(mesh.vertices, mesh.faces)
    v, f = split_at_planes(v, f, planes)
    welded = trimesh.Trimesh(v, f, process=True)  # the two sides of each cut share their vertices again
    v, f = np.asarray(welded.vertices), np.asarray(welded.faces)
    wide = len(v) > 65535
    return {"name": name, "segment": segment, "tube": tube, "faces": int(len(f)), "faces_exact": int(len(mesh.faces)),
            "how": how, "positions": _b64(v, "<f4"), "index": _b64(f, "<u4" if wide else "<u2"),
            "index_bits": 32 if wide else 16}


def bend_planes(designs) -> list[float]:
    """z (mm, design frame) of every notch base and end of ``designs``: where the page's tubes bend."""
    out = []
    for d in designs:
        for z, row in zip(d.notches.z_bases(d.base_length), d.notches.rows):
            out += [z, z + row.h]
    return sorted(set(out))


def _jsonable(obj):
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _b64(obj, "<f4") if obj.dtype == np.float32 else _jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def _script_text(text: str) -> str:
    """``text`` safe inside a <script> element (no early end tag, no comment-escape states)."""
    low = text.lower()
    if "</script" in low or "<!--" in low:
        raise ValueError("embedded script text holds </script or <!--")
    return text


def _data_json(data: dict) -> str:
    return json.dumps(_jsonable(data), separators=(",", ":"), ensure_ascii=False, allow_nan=False).replace("</", "<\\/")


# --------------------------------------------------------------------------- static tables


def _esc(v) -> str:
    return html.escape(str(v), quote=True)


def _num(v, fmt: str = ".4g") -> str:
    return "—" if v is None else format(v, fmt)


def checks_table(rows: list[tuple[str | None, dict]]) -> str:
    """The checks as a table: status, code, rule, where, message (sorted fail, warn, pass)."""
    order = {"fail": 0, "warn": 1, "pass": 2}
    rows = sorted(rows, key=lambda r: (order.get(r[1]["status"], 3), r[1]["code"]))
    out = ['<table class="checks"><thead><tr><th>status</th><th>code</th><th>rule</th><th>where</th>'
           '<th>message</th></tr></thead><tbody>']
    for where, c in rows:
        w = " ".join(x for x in (where or "", f"notch {c['notch']}" if c.get("notch") else "") if x)
        out.append(f'<tr class="{_esc(c["status"])}"><td><span class="badge {_esc(c["status"])}">{_esc(c["status"].upper())}'
                   f'</span></td><td>{_esc(c["code"])}</td><td>{_esc(c["name"])}</td><td>{_esc(w or "—")}</td>'
                   f'<td>{_esc(c["message"])}</td></tr>')
    out.append("</tbody></table>")
    return "\n".join(out)


def notch_table(notches: list[dict]) -> str:
    """report.json's notch rows (mm, 1/mm, strain in %)."""
    head = ("notch", "z base mm", "h mm", "c mm", "g outer mm", "g inner mm", "φ outer °", "κ design 1/mm",
            "strain design %")
    out = ['<table class="notches"><thead><tr>' + "".join(f"<th>{h}</th>" for h in head) + "</tr></thead><tbody>"]
    for r in notches:
        cells = (r["index"], _num(r["z_base"], ".4f"), _num(r["h"], ".4f"), _num(r["c"], ".4f"), _num(r["g_outer"], ".4f"),
                 _num(r["g_inner"], ".4f"), _num(np.degrees(r["phi_outer"]), ".0f"), _num(r["kappa_design"], ".5f"),
                 _num(100 * r["strain_design"], ".3f"))
        out.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
    out.append("</tbody></table>")
    return "\n".join(out)


def _badges(statuses) -> str:
    st = list(statuses)
    return "".join(f'<span class="badge {s}">{st.count(s)} {s.upper()}</span>' for s in ("fail", "warn", "pass")
                   if st.count(s)) + f'<span class="summary-text">{_esc(summary(st))}</span>'


# --------------------------------------------------------------------------- pages


def pair_page(resolved, report: dict, meshes) -> bytes:
    """report.html of one tube pair (``report``: its report.json dict, checks and q_range in it)."""
    d = resolved.design
    qr = report["q_range"]
    data = {"kind": "pair", "name": d.name, "frame": "simulate",
            "kinematics": {"segments": [pair_grid(resolved, qr["q_min"], qr["q_max"])]},
            "q_design": float(f"{resolved.q:.3f}"),
            "meshes": [_mesh_entry(t, getattr(meshes, t), 0, t, bend_planes([d])) for t in ("outer", "inner")]}
    checks = [(None, c) for c in report["checks"]]
    facts = [("section", f"{d.shape}, {d.cut} cut, {d.fabrication.method}"),
             ("tubes", f"outer {d.outer.od:g}×{d.outer.wall:g} mm, inner {d.inner.od:g}×{d.inner.wall:g} mm, "
                       f"{d.outer.material.name}"),
             ("notches", f"{len(report['notches'])}; q range {qr['q_min']:.4g} … {qr['q_max']:.4g} mm; "
                         f"design q {resolved.q:.4g} mm, τ {resolved.tau:.4g} N")]
    body = (f"<h2>Notches</h2>\n{notch_table(report['notches'])}\n<h2>Checks</h2>\n{checks_table(checks)}")
    return _page(d.name, "tube pair", facts, [c for _, c in checks], data, body)


def robot_page(rr, report: dict, seg_reports: list[dict], seg_meshes: list, workspace_tips: np.ndarray) -> bytes:
    """report.html of a multi-segment robot: its tubes, a slider per joint and the workspace cloud."""
    planes = bend_planes([s.design for s in rr.segments])
    data = {"kind": "robot", "name": rr.robot.name, "frame": "robot base",
            "kinematics": robot_grid(rr),
            "q_design": [float(f"{s.resolved.q:.3f}") for s in rr.segments],
            "workspace": np.asarray(workspace_tips, np.float32), "workspace_count": int(len(workspace_tips)),
            "meshes": [_mesh_entry(f"segment {k + 1} {t}", getattr(m, t), k, t, planes)
                       for k, m in enumerate(seg_meshes) for t in ("outer", "inner")]}
    rows = [(f"segment {k + 1}", c) for k, sr in enumerate(seg_reports) for c in sr["checks"]]
    from cppr_fab.checks.robot_load_cases import label  # a load check's segment, else "robot"

    rows += [(f"segment {label(c)}" if label(c) != "robot" else "robot", c) for c in report["checks"]]
    facts = [("segments", f"{rr.m}; open lumen {report['lumen_mm']:.4g} mm"),
             ("workspace", f"{report['workspace']['samples']} joint sets, reachable volume ≈ "
                           f"{report['workspace']['volume_mm3']['voxel']:.4g} mm³")]
    body = []
    for k, sr in enumerate(seg_reports):
        body.append(f"<details><summary>Segment {k + 1} notches ({len(sr['notches'])}; folder "
                    f"{_esc(rr.segments[k].design.name)}/)</summary>\n{notch_table(sr['notches'])}\n</details>")
    body.append(f"<h2>Checks</h2>\n{checks_table(rows)}")
    return _page(rr.robot.name, f"{rr.m}-segment robot", facts, [c["status"] for _, c in rows], data, "\n".join(body))


def _page(name: str, kind: str, facts, statuses, data: dict, body: str) -> bytes:
    statuses = [s if isinstance(s, str) else s["status"] for s in statuses]
    fact_rows = "".join(f"<tr><th>{_esc(k)}</th><td>{_esc(v)}</td></tr>" for k, v in facts)
    scripts = "\n".join(f'<script type="text/plain" id="{sid}">{_script_text(_vendor(f))}</script>'
                        for sid, f in (("three-core", "vendor/three.core.min.js"), ("three-module", "vendor/three.module.min.js"),
                                       ("three-orbit", "vendor/OrbitControls.js")))
    parts = {"TITLE": _esc(name), "KIND": _esc(kind), "BADGES": _badges(statuses), "FACTS": fact_rows,
             "THREE": _esc(THREE_VERSION), "BODY": body, "DATA": _data_json(data), "VENDOR": scripts,
             "VIEWER": _script_text(_vendor("viewer.js"))}
    # one pass: a name or message holding "{{...}}" is not substituted again
    return re.sub(r"\{\{([A-Z]+)\}\}", lambda m: parts[m.group(1)], _vendor("html_template.html")).encode("utf-8")

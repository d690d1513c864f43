"""report.md and its figures: content, links, figure sanity, determinism, and report.json's schema."""

from __future__ import annotations

import json
import re
import struct
import subprocess
import sys
from importlib import resources

import jsonschema
import numpy as np
import pytest

from cppr_fab import checks
from cppr_fab.report import figures as plots
from cppr_fab.app.build import base_report
from cppr_fab.model.design import resolve
from cppr_fab.app.design_file import parse_design
from cppr_fab.report.markdown import FIGURES, report_markdown, write_report
from helpers import template


def _report_dict(resolved, results) -> dict:
    """report.json as the build assembles it, with the keys this module defines."""
    rep = base_report(resolved)
    verified = {"holds": True, "watertight": True, "bodies": 1, "volume_mm3": 12.5, "planes": 3,
                "area": {"worst_relative_deviation": 0.001, "bound": 0.01, "notch": 1, "z_mm": 5.5},
                "centroid": {"worst_deviation_mm": 0.001, "bound_mm": 0.01, "notch": 1, "z_mm": 5.5}, "problems": []}
    rep["tubes"] = {t: {"triangles": 1000, "volume_mm3": 12.5, "watertight": True, "verified": verified}
                    for t in ("outer", "inner")}
    rep["checks"] = checks.checks_to_json(results)
    rep["q_range"] = checks.q_range_to_json(resolved)
    return rep


def _build(folder, name: str, **inner_tube):
    data = template(name)
    data["inner_tube"].update(inner_tube)
    r = resolve(parse_design(data))
    results = checks.run_checks(r)
    rep = _report_dict(r, results)
    return r, results, rep, write_report(folder, r, rep, results)


@pytest.fixture(scope="module")
def table1(tmp_path_factory):
    folder = tmp_path_factory.mktemp("table1")
    r, results, rep, written = _build(folder, "table1_nitinol")
    return {"folder": folder, "resolved": r, "checks": results, "report": rep, "written": written}


@pytest.fixture(scope="module")
def hexagon(tmp_path_factory):
    folder = tmp_path_factory.mktemp("hexagon")
    # Table II's own inner tube (6.54 mm corners) spins in the bore: one check fails (C102)
    r, results, rep, written = _build(folder, "design3_hexagon_arc160", od=6.54)
    return {"folder": folder, "resolved": r, "checks": results, "report": rep, "written": written}


def _png(path) -> tuple[int, int, list[bytes], np.ndarray]:
    """Width and height (from IHDR), chunk types and RGB pixels of a PNG."""
    from PIL import Image

    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    i, kinds = 8, []
    while i < len(data):
        n, kind = struct.unpack(">I4s", data[i:i + 8])
        if kind == b"IHDR":
            w, h = struct.unpack(">II", data[i + 8:i + 16])
        kinds.append(kind)
        i += 12 + n
    with Image.open(path) as im:
        rgb = np.asarray(im.convert("RGB"), dtype=float)
    return w, h, kinds, rgb


# --------------------------------------------------------------------------- files and links


def test_writes_report_and_figures(table1):
    assert table1["written"] == ["report.md", *FIGURES, "fig_parts.png"]  # the picture of the parts last
    for name in table1["written"]:
        assert (table1["folder"] / name).is_file()


def test_every_link_resolves(table1, hexagon):
    for case in (table1, hexagon):
        text = (case["folder"] / "report.md").read_text("utf-8")
        links = re.findall(r"\]\(([^)]+)\)", text)
        assert set(links) == {*FIGURES, "fig_parts.png"}
        for link in links:
            assert not link.startswith(("/", "http")) and (case["folder"] / link).is_file()
            assert link in case["written"]


@pytest.mark.parametrize("name", list(FIGURES))
def test_figures_have_their_size_and_are_not_blank(table1, name):
    w, h, kinds, rgb = _png(table1["folder"] / name)
    W, H = plots.SIZES[name]
    assert (w, h) == (round(W * plots.DPI), round(H * plots.DPI))
    assert not {b"tEXt", b"iTXt", b"zTXt", b"tIME"} & set(kinds)  # no software string, no date
    assert rgb.std() > 10.0  # not a blank canvas
    colours = np.unique(rgb.reshape(-1, 3)[::7], axis=0)
    assert len(colours) > 30  # lines, fills and text in several colours


def test_write_report_is_deterministic(table1, tmp_path):
    r, results, rep = table1["resolved"], table1["checks"], table1["report"]
    written = write_report(tmp_path, r, rep, results)
    assert written == table1["written"]
    for name in written:
        assert (tmp_path / name).read_bytes() == (table1["folder"] / name).read_bytes(), name


def test_figures_are_identical_in_a_fresh_process(table1, tmp_path):
    code = ("import sys, pathlib; from cppr_fab.report import figures as plots; from cppr_fab.app import design_file; "
            "from cppr_fab.model import design; "
            "r = design.resolve(design_file.parse_design(__import__('json').loads(sys.argv[1]))); "
            "[(pathlib.Path(sys.argv[2]) / k).write_bytes(v) for k, v in plots.all_figures(r).items()]")
    subprocess.run([sys.executable, "-c", code, json.dumps(template("table1_nitinol")), str(tmp_path)], check=True)
    for name in FIGURES:
        assert (tmp_path / name).read_bytes() == (table1["folder"] / name).read_bytes(), name


def test_build_without_figures_writes_no_png_and_says_so(tmp_path, table1):
    from cppr_fab.app.build import build

    res = build(parse_design(template("table1_nitinol")), tmp_path, figures=False, step=False)
    assert not list(res.folder.glob("*.png")) and not [f for f in res.files if f.endswith(".png")]
    text = (res.folder / "report.md").read_text("utf-8")
    assert "Figures were skipped" in text and "![" not in text and "fig_" not in text
    # the checks are those a build with figures reports (the fixture's report is written from the
    # design checks alone, without meshes or laser files, so it lacks the build's rows C610 and C611)
    with_figs = (table1["folder"] / "report.md").read_text("utf-8")
    checks_md = text.split("## Notch table")[0].split("## Checks")[1]
    assert "| C610 | fab.mesh_verified |" in checks_md and "| C611 | fab.laser_files_match_mesh |" in checks_md
    assert "".join(ln for ln in checks_md.splitlines(keepends=True) if "C610" not in ln and "C611" not in ln) == \
        with_figs.split("## Notch table")[0].split("## Checks")[1]


# --------------------------------------------------------------------------- content


def test_report_md_summary_and_tables(table1):
    text = (table1["folder"] / "report.md").read_text("utf-8")
    assert text.startswith("# CPPR design report: table1_nitinol")
    for needle in ("OD 4.02 mm, wall 0.16 mm", "E = 67 GPa", "ε_max = 6 %", "design strain ε_FS | 2 %",
                   "q ∈ [-3.25, 2.95] mm", "exit status 0", "## Notch table", "1000 triangles", "| C301 |"):
        assert needle in text, needle
    notch_rows = [ln for ln in text.splitlines() if re.match(r"\| \d+ \| ", ln)]
    assert len(notch_rows) == 10
    assert "| 10 | 59.09 | 2.35 | 3.27 | 3.72 | 3.18 | 0 | π |" in text
    for line in text.splitlines():  # every table row keeps its column count (messages escape their pipes)
        if line.startswith("| status | code"):
            cols = line.count(" | ")
        if line.startswith("| warn ") or line.startswith("| pass "):
            assert len(re.findall(r"(?<!\\)\|", line)) - 1 == cols + 1


def test_a_design_point_outside_the_actuation_range_is_said_to_be(table1, hexagon):
    # Table I: the flat table reaches 2 % at q = 3.99 mm, the laser's radial walls (C609) at 2.95 mm
    line = next(ln for ln in (table1["folder"] / "report.md").read_text("utf-8").splitlines()
                if ln.startswith("| design point |"))
    assert "q = 3.993 mm" in line and "outside the actuation range [-3.25, 2.95] mm" in line
    line = next(ln for ln in (hexagon["folder"] / "report.md").read_text("utf-8").splitlines()
                if ln.startswith("| design point |"))
    assert "outside" not in line  # its range ends at the design point


def test_failures_come_first(hexagon):
    text = (hexagon["folder"] / "report.md").read_text("utf-8")
    assert "**1 check(s) fail** — exit status 1" in text
    findings = text.split("### Findings (failures first)")[1].split("###")[0]
    rows = [ln for ln in findings.splitlines() if ln.startswith("| **FAIL**") or ln.startswith("| warn")]
    assert rows and rows[0].startswith("| **FAIL** | C102 | clearance.rotation")
    rules = text.split("### Every rule")[1].split("Rules:")[0]
    first = [ln for ln in rules.splitlines() if ln.startswith("| **FAIL**") or ln.startswith("| pass")][0]
    assert "C102" in first


def test_markdown_is_a_pure_function(table1):
    r, results, rep = table1["resolved"], table1["checks"], table1["report"]
    a = report_markdown(r, rep, results, list(FIGURES), parts="fig_parts.png")
    assert a == (table1["folder"] / "report.md").read_text("utf-8")
    minimal = report_markdown(r, {}, results, [])  # the report dict's keys are optional for the text
    assert "## Notch table" in minimal and "![" not in minimal


# --------------------------------------------------------------------------- figure data


def test_shapes_show_the_push_pull_asymmetry(table1):
    r = table1["resolved"]
    s = plots.actuated_shapes(r, [-4.0, 4.0])
    (xm, zm), (xp, zp) = s.tips
    assert xm < 0 < xp
    assert abs(xp + xm) > 1.0 and abs(zp - zm) > 1.0  # not mirror images (Table I: 17.6 vs −14.9 mm)
    h1, c = r.design.notches.rows[0].h, r.design.notches.c
    assert s.bases[0, 1] == pytest.approx([0.0, h1 + c])  # pushing: notch 1 stays straight
    assert s.bases[1, 1, 0] > 0  # pulling bends it
    assert np.allclose(s.lines[0][0], [0.0, 0.0]) and np.allclose(s.lines[0][-1], s.tips[0])


def test_shape_figure_draws_the_desired_curve_when_known(hexagon):
    assert hexagon["resolved"].curve is not None
    sw = checks.sweep(hexagon["resolved"])
    q = plots.shape_qs(sw)
    assert q[0] == sw.q_lo and q[-1] == sw.q_hi and 0.0 in q and len(q) >= 9


def test_workspace_surface_rotates_the_tip_locus(table1):
    sw = checks.sweep(table1["resolved"])
    X, Y, Z = plots.workspace_surface(sw)
    r = np.hypot(X, Y)
    # every row is one sweep sample turned about the axis: its radius |x_tip| and height z_tip
    tips = np.column_stack([np.abs(sw.shape.x[:, -1]), sw.shape.z[:, -1]])
    for k in range(X.shape[0]):
        assert r[k] == pytest.approx(np.full(X.shape[1], r[k, 0]), abs=1e-12)
        assert np.all(Z[k] == Z[k, 0])
        assert np.min(np.hypot(*(tips - [r[k, 0], Z[k, 0]]).T)) < 1e-12
    # from the pushed end of the range to the pulled end, a full turn (first column = last)
    assert (r[0, 0], Z[0, 0]) == pytest.approx(tuple(tips[0])) and (r[-1, 0], Z[-1, 0]) == pytest.approx(tuple(tips[-1]))
    assert np.allclose(X[:, 0], X[:, -1]) and np.allclose(Y[:, -1], 0.0, atol=1e-12)


def test_notch_pattern_centres_cuts_opposite_the_backbone(table1):
    r = table1["resolved"]
    out = plots.notch_pattern(r, "outer")
    inn = plots.notch_pattern(r, "inner")
    P = np.pi * 4.02
    assert out["perimeter"] == pytest.approx(P) and inn["z0"] == -20.0
    j, z, h, sc, arc = out["cuts"][0]  # φ_o = π: backbone at −x, cut centred at +x (ψ = 0)
    assert (j, h, sc) == (1, 2.17, 0.0) and z == 10.0
    assert arc == pytest.approx(4 * 2.01 * np.arctan2(np.sqrt(3.63), np.sqrt(4.02 - 3.63)))
    assert out["cuts"][5][3] == pytest.approx(P / 2)  # φ_o = 0: cut centred at −x
    assert inn["cuts"][0][3] == pytest.approx(np.pi * 3.5 / 2)


def test_plots_import_matplotlib_only_when_rendering():
    code = ("import sys, cppr_fab.report.figures, cppr_fab.report.markdown; assert 'matplotlib' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True)


# --------------------------------------------------------------------------- report.json schema


def _schema() -> dict:
    return json.loads(resources.files("cppr_fab").joinpath("schema/report.schema.json").read_text("utf-8"))


def test_report_schema_is_valid_and_documents_every_key():
    schema = _schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    assert schema["additionalProperties"] is False
    for key, sub in schema["properties"].items():
        assert "description" in sub or "$ref" in sub or "enum" in sub or "const" in sub, key


def test_report_json_validates(table1, hexagon):
    v = jsonschema.Draft202012Validator(_schema())
    for case in (table1, hexagon):
        rep = json.loads(json.dumps({**case["report"], "files": case["written"], "laser": {"anything": 1}}))
        errors = sorted(v.iter_errors(rep), key=lambda e: list(e.path))
        assert not errors, [f"{list(e.path)}: {e.message}" for e in errors[:5]]
    bad = json.loads(json.dumps(table1["report"]))
    bad["checks"][0]["status"] = "ok"
    assert not v.is_valid(bad)


def _drawn(draw, resolved, *args):
    """The matplotlib Figure a renderer draws (before it becomes PNG bytes)."""
    import matplotlib
    from matplotlib.figure import Figure

    with matplotlib.rc_context(plots._RC):
        fig = Figure(figsize=(8, 5))
        draw(fig, resolved, *args)
    return fig


def test_many_notches_get_a_colour_bar_and_sparse_labels():
    from helpers import uniform_design

    few, many = (resolve(parse_design(uniform_design(n))) for n in (12, 45))
    # strain: a colour bar keyed by notch always; up to 20 notches each line's number at both ends too
    f = _drawn(plots._draw_strain, few, checks.sweep(few))
    labels = [t.get_text() for t in f.axes[0].get_legend().get_texts()]
    assert len(f.axes) == 2 and f.axes[1].get_ylabel() == "notch (1 = proximal)"
    assert not any("notch" in t for t in labels)
    assert sorted(int(t.get_text()) for t in f.axes[0].texts) == sorted(2 * list(range(1, 13)))
    f = _drawn(plots._draw_strain, many, checks.sweep(many))
    labels = [t.get_text() for t in f.axes[0].get_legend().get_texts()]
    assert len(f.axes) == 2 and f.axes[1].get_ylabel() == "notch (1 = proximal)" and not f.axes[0].texts
    assert not any("notch" in t for t in labels)
    assert f.axes[1].get_ylim() == (0.5, 45.5)  # one band per notch, 1 … 45
    curves = [seg for c in f.axes[0].collections for seg in c.get_segments()]  # every notch, as one artist
    assert len(f.axes[0].collections) == 1 and len(curves) == 45
    peak = checks.sweep(many).strain.max(axis=2)
    assert np.allclose(curves[44], np.column_stack([checks.sweep(many).q, 100 * peak[:, 44]]))
    # pattern: every cut drawn, at most 20 numbered plus the last: 1, 4, 7, …, 43, 45
    f = _drawn(plots._draw_pattern, many)
    # every cut drawn: the outer ones are centred on the seam ψ = 0 (φ_o = π) and come in two pieces
    for ax, pieces in zip(f.axes, (90, 45)):
        numbers = [int(t.get_text()) for t in ax.texts]
        assert numbers == list(range(1, 45, 3)) + [45]
        assert sum(len(c.get_paths()) for c in ax.collections) == pieces

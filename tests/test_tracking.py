"""Tracking points (notch bases and tip per q), their CSV, and the paper's RMS shape error.

The positions are checked against an independent composition of planar homogeneous transforms
(arc of curvature κ_j over h_j, then the straight c) in the paper's frame (origin at notch 1's base),
and in the base frame against the design file's notch positions, and the error against numbers worked out
by hand: a measurement that is the model shifted by (0.3, −0.4) mm is 0.5 mm off at every notch,
so its RMS error is 0.5 mm and its share 0.5 / L whatever the design.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from cppr_fab.app.cli import main
from cppr_fab.app.design_file import load_design
from cppr_fab.app.tracking_io import read_measured_csv, tracking_csv
from cppr_fab.model import mechanics as mech
from cppr_fab.model.design import resolve
from cppr_fab.model.errors import DesignError
from cppr_fab.model.tracking import robot_length, rms_shape_error, tracking_points
from helpers import ROOT

TABLE1 = ROOT / "templates" / "table1_nitinol.json"
ARC = ROOT / "templates" / "design3_hexagon_arc160.json"


def _design(path=TABLE1):
    return resolve(load_design(path)).design


def _by_hand(design, q):
    """Notch bases and tip by multiplying 3×3 planar transforms (x, z, heading) notch by notch."""
    p = mech.notch_pairs(design)
    st = mech.solve_q(p, [q])
    T = np.eye(3)  # columns: x axis (bending), z axis (heading), origin
    pts = []
    for j in range(p.n):
        pts.append((T[0, 2], T[1, 2]))
        k, h = float(st.kappa[0, j]), float(st.l[0, j])
        th = k * h
        # arc of curvature k over length h, heading from +z toward +x
        u = (1 - math.cos(th)) / k if k else 0.0  # sideways (x) travel
        w = math.sin(th) / k if k else h  # forward (z) travel
        bend = np.array([[math.cos(th), math.sin(th), u], [-math.sin(th), math.cos(th), w], [0, 0, 1]])
        reach = p.c + (design.tip_length if j == p.n - 1 else 0.0)
        straight = np.array([[1, 0, 0], [0, 1, reach], [0, 0, 1]])
        T = T @ bend @ straight
    pts.append((T[0, 2], T[1, 2]))
    return np.array(pts)


@pytest.mark.parametrize("q", [-2.0, 0.0, 1.5, 3.9])
def test_points_agree_with_hand_composed_transforms(q):
    d = _design()
    tr = tracking_points(d, [q], "notch1")
    got = np.column_stack([tr.x[0], tr.z[0]])
    # same model, two compositions: agreement to float round-off over ~60 mm
    assert got == pytest.approx(_by_hand(d, q), abs=1e-9)
    # the base frame (the default) is the same points with z up by base_length, the headings unchanged
    base = tracking_points(d, [q])
    assert base.frame == "base" and tr.frame == "notch1"
    assert np.column_stack([base.x[0], base.z[0]]) == pytest.approx(_by_hand(d, q) + [0.0, d.base_length], abs=1e-9)
    assert np.array_equal(base.angle, tr.angle)


def test_straight_at_zero_and_the_length():
    d = _design()
    tr = tracking_points(d, [0.0])
    # straight, the base frame's notch bases are where the design file puts them (values.z_bases)
    z = np.asarray(d.notches.z_bases(d.base_length))
    assert np.all(tr.x[0] == 0) and np.all(tr.angle[0] == 0)
    assert tr.z[0, :-1] == pytest.approx(z, abs=1e-12)
    assert tr.z[0, -1] == pytest.approx(d.base_length + robot_length(d), abs=1e-12)  # the tip is L beyond notch 1
    assert tracking_points(d, [0.0], "notch1").z[0, :-1] == pytest.approx(z - d.base_length, abs=1e-12)
    assert robot_length(d) == pytest.approx(sum(r.h for r in d.notches.rows) + d.notches.n * d.notches.c
                                            + d.tip_length)


def test_rms_error_by_hand():
    rng = np.random.default_rng(3)
    model = rng.normal(size=(4, 7, 2)) * 10
    shift = np.array([0.3, -0.4])
    assert rms_shape_error(model + shift, model, 50.0) == pytest.approx([0.5 / 50.0] * 4, rel=1e-12)
    # uneven errors: 3 notches off by 1, 2 and 2 mm -> sqrt((1 + 4 + 4) / 3) = sqrt(3)
    a = np.zeros((1, 3, 2))
    b = np.array([[[1.0, 0.0], [0.0, 2.0], [-1.2, 1.6]]])
    assert rms_shape_error(a, b, 10.0)[0] == pytest.approx(math.sqrt(3.0) / 10.0, rel=1e-12)
    with pytest.raises(ValueError):
        rms_shape_error(a, b[:, :2], 10.0)
    with pytest.raises(ValueError):
        rms_shape_error(a, b, 0.0)


def test_csv_round_trip():
    d = _design()
    tr = tracking_points(d, [-1.0, 2.0])
    text = tracking_csv(tr)
    lines = text.splitlines()
    assert lines[0] == "q_mm,notch,x_mm,z_mm,angle_deg"
    assert len(lines) == 1 + 2 * (d.notches.n + 1)
    assert lines[1].startswith("-1.0,1,") and lines[d.notches.n + 1].startswith("-1.0,tip,")
    m = read_measured_csv(text, d.notches.n)
    assert m.q.tolist() == [-1.0, 2.0]
    assert m.bases[:, :, 0] == pytest.approx(tr.x[:, :-1], abs=1e-6)  # 6 decimals written
    assert m.tips[:, 1] == pytest.approx(tr.z[:, -1], abs=1e-6)


def _simulate_csv(capsys, path, qs):
    assert main(["simulate", str(path), f"--q={qs}", "--shape"]) == 0
    return capsys.readouterr().out


def test_simulate_shape_gives_json_and_csv(capsys):
    text = _simulate_csv(capsys, TABLE1, "-2,0,3")
    d = _design()
    m = read_measured_csv(text, d.notches.n)
    tr = tracking_points(d, [-2.0, 0.0, 3.0])
    assert m.bases[:, :, 1] == pytest.approx(tr.z[:, :-1], abs=1e-6)
    assert main(["simulate", str(TABLE1), "--q=-2,0,3", "--shape", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    pts = data["results"][2]["points"]
    assert [p["notch"] for p in pts] == [*range(1, d.notches.n + 1), "tip"]
    assert pts[-1]["x_mm"] == pytest.approx(data["results"][2]["tip_x_mm"], abs=1e-6)


def _shifted(text: str, dx: float, dz: float, drop_angle: bool = False) -> str:
    out = [text.splitlines()[0].replace(",angle_deg", "") if drop_angle else text.splitlines()[0]]
    for ln in text.splitlines()[1:]:
        q, notch, x, z, a = ln.split(",")
        row = [q, notch, f"{float(x) + dx:.6f}", f"{float(z) + dz:.6f}"] + ([] if drop_angle else [a])
        out.append(",".join(row))
    return "\n".join(out) + "\n"


@pytest.mark.parametrize("path", [TABLE1, ARC], ids=["table1", "design3"])
def test_compare_reproduces_the_rms_error_of_a_known_offset(path, tmp_path, capsys):
    d = _design(path)
    qs = "-1,0,2.5"
    measured = tmp_path / "measured.csv"
    measured.write_text(_shifted(_simulate_csv(capsys, path, qs), 0.3, -0.4, drop_angle=True))
    out = tmp_path / "out"
    assert main(["compare", str(path), str(measured), "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    folder = out / f"{d.name}_compare"
    res = json.loads((folder / "compare.json").read_text())
    L = robot_length(d)
    assert res["length_mm"] == pytest.approx(L)
    assert [r["q_mm"] for r in res["results"]] == [-1.0, 0.0, 2.5]
    for r in res["results"]:
        # every notch 0.5 mm off (to the 1e-6 mm the CSV carries): RMS 0.5 mm, share 0.5 / L
        assert r["rms_error_mm"] == pytest.approx(0.5, abs=2e-6)
        assert r["rms_error_share_of_length"] == pytest.approx(0.5 / L, abs=2e-6 / L)
        assert r["tip_error_mm"] == pytest.approx(0.5, abs=2e-6)
        assert len(r["notch_error_mm"]) == d.notches.n
    assert f"{100 * 0.5 / L:.3g} %" in printed
    png = (folder / "fig_compare.png").read_bytes()
    assert png.startswith(b"\x89PNG")
    assert main(["compare", str(path), str(measured), "-o", str(out)]) == 0  # deterministic bytes
    assert (folder / "fig_compare.png").read_bytes() == png


@pytest.mark.parametrize("edit,needle", [
    (lambda t: t.replace("q_mm,notch,x_mm,z_mm,angle_deg", "q_mm,notch,x_mm,angle_deg"), "missing z_mm"),
    (lambda t: t.replace("q_mm,notch", "q_mm,notch,camera", 1), "line 1 (header)"),
    (lambda t: _line(t, 3, lambda f: [f[0], f[1], "abc", *f[3:]]), "line 3, column x_mm"),
    (lambda t: _line(t, 4, lambda f: [f[0], f[1], f[2], "nan", f[4]]), "line 4, column z_mm"),
    (lambda t: _line(t, 2, lambda f: [f[0], "99", *f[2:]]), "line 2, column notch"),
    (lambda t: _line(t, 3, lambda f: [f[0], "1", *f[2:]]), "line 3, column notch"),  # notch 1 twice
    (lambda t: "\n".join(ln for k, ln in enumerate(t.splitlines()) if k != 5) + "\n", "lacks notch(es) 5"),
    (lambda t: _line(t, 2, lambda f: f[:3]), "line 2: has 3 fields"),
    (lambda t: t.replace("3.0,", "1000.0,"), "column q_mm"),  # beyond the pull limit
])
def test_bad_measurements_exit_2_naming_line_and_column(edit, needle, tmp_path, capsys):
    text = _simulate_csv(capsys, TABLE1, "0,3")
    bad = tmp_path / "bad.csv"
    bad.write_text(edit(text))
    out = tmp_path / "out"
    assert main(["compare", str(TABLE1), str(bad), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert needle in err and "bad.csv" in err and "invalid measurement" in err
    assert not out.exists()  # nothing written


def _line(text: str, k: int, change) -> str:
    lines = text.splitlines()
    lines[k - 1] = ",".join(change(lines[k - 1].split(",")))
    return "\n".join(lines) + "\n"


def test_measured_csv_errors_are_design_errors():
    with pytest.raises(DesignError, match="no data rows"):
        read_measured_csv("q_mm,notch,x_mm,z_mm\n", 3)


def test_build_writes_the_tracking_table(tmp_path):
    assert main(["build", "--no-step", str(TABLE1), "-o", str(tmp_path), "-q", "--no-figures"]) == 0
    folder = tmp_path / "table1_nitinol"
    report = json.loads((folder / "report.json").read_text())
    d = _design()
    tr = report["tracking"]
    qs = [c["q_mm"] for c in tr["configurations"]]
    assert qs == sorted(qs) and 0.0 in qs and round(report["q_design"], 3) in qs
    assert qs[0] == pytest.approx(report["q_range"]["q_min"], abs=5e-4)
    # the range end, or the design point when it lies beyond it: Table I's flat-cut design point (3.99 mm)
    # is past the 2.95 mm its laser-cut notches allow, and the table keeps both
    assert qs[-1] == pytest.approx(max(report["q_range"]["q_max"], report["q_design"]), abs=5e-4)
    m = read_measured_csv((folder / "tracking.csv").read_text(), d.notches.n)
    assert m.q.tolist() == qs
    for k, conf in enumerate(tr["configurations"]):
        xz = [(p["x_mm"], p["z_mm"]) for p in conf["points"][:-1]]
        assert m.bases[k] == pytest.approx(np.array(xz), abs=1e-12)  # the same numbers in both
    assert "tracking.csv" in report["files"]
    # base frame, named; compare takes the build's own table without options and finds no error
    assert tr["frame"] == "base" and "proximal end" in tr["frame_definition"]
    assert main(["compare", str(TABLE1), str(folder / "tracking.csv"), "-o", str(tmp_path / "cmp"), "--json"]) == 0
    res = json.loads((tmp_path / "cmp" / "table1_nitinol_compare" / "compare.json").read_text())
    assert res["frame"] == "base"
    assert max(r["rms_error_mm"] for r in res["results"]) <= 1e-6  # the CSV's 6 decimals

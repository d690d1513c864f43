"""The calibration block in every command that evaluates the kinematics (docs/as-built.md):
check, build, simulate (--q, --shape, --figure, --joints), ik and calibrate --segment.

Each command's numbers are held against the as-built model evaluated here directly from
model/as_built.py (pairs, solve, mechanics.shape, composed by hand for robots), never through
the command's own path; and a block whose terms are all zero gives the paper's numbers exactly.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math

import numpy as np
import pytest
from scipy.stats import t as student_t

from cppr_fab.app.cli import main
from cppr_fab.app.design_file import load_design
from cppr_fab.model import as_built as ab
from cppr_fab.model import mechanics as mech
from cppr_fab.model.design import resolve
from helpers import ROOT

TABLE1 = ROOT / "templates" / "table1_nitinol.json"
SEC5 = ROOT / "templates" / "sec5_two_segment_nitinol.json"
BLOCK = {"clearance_mm": 0.05, "friction": 0.1, "depth_offset_outer_mm": 0.01, "depth_offset_inner_mm": 0.01,
         "first_notch_release": 0.3}
TERMS = ab.from_block(BLOCK)
EXACT = 1e-9  # mm, N, strain: the command and the model evaluate the same closed forms (round-off)


def _write(path, data) -> str:
    path.write_text(json.dumps(data, indent=2))
    return str(path)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("asbuilt")
    data = json.loads(TABLE1.read_text())
    zero = {"clearance_mm": 0.0, "friction": 0.0, "depth_offset_outer_mm": 0.0, "first_notch_release": 0.0}
    robot = json.loads(SEC5.read_text())
    robot["segments"][0]["calibration"] = {"friction": 0.1, "clearance_mm": 0.05}
    robot["segments"][1]["calibration"] = {"friction": 0.1, "depth_offset_outer_mm": 0.01}
    return {"tmp": tmp, "calibrated": _write(tmp / "cal.json", {**data, "calibration": BLOCK}),
            "zero": _write(tmp / "zero.json", {**data, "calibration": zero}),
            "clearance_only": _write(tmp / "clear.json", {**data, "calibration": {"clearance_mm": 0.05}}),
            "robot": _write(tmp / "robot.json", robot)}


@pytest.fixture(scope="module")
def table1():
    return resolve(load_design(TABLE1)).design


def _run(capsys, *argv) -> tuple[int, str, str]:
    rc = main([str(a) for a in argv])
    out = capsys.readouterr()
    return rc, out.out, out.err


def _tip(d, terms, q, direction=ab.OUT, base=None):
    """(x, z, θ, τ) of the tip, the robot as built, planar, z in the robot base frame (mm, rad, N)."""
    p = ab.pairs(d, terms, base)
    st = ab.solve(p, np.atleast_1d(q), terms, direction)
    sh = mech.shape(p, st, d.tip_length)
    return sh.x[:, -1], sh.z[:, -1] + d.base_length, sh.theta[:, -1], st.tau


# ------------------------------------------------------------------------------------------ check


def test_check_judges_the_robot_as_built_and_fit_and_fabrication_as_cut(files, table1, capsys):
    rc, out, err = _run(capsys, "check", files["calibrated"], "--json")
    assert "as built (kinematic checks): δ_eff = 0.05 mm, μ = 0.1" in err
    got = {(c["code"], c["notch"]): c for c in json.loads(out)}
    _, out0, err0 = _run(capsys, "check", TABLE1, "--json")
    assert "as built" not in err0
    nominal = {(c["code"], c["notch"]): c for c in json.loads(out0)}
    assert got.keys() == nominal.keys()
    p = ab.pairs(table1, TERMS)
    moved = 0
    for (code, notch), c in got.items():
        if code == "C301":  # strain: the larger of moving out and back, at the q it names
            q = [c["extra"]["q_mm"]]
            peak = max(mech.edge_strains(p, ab.solve(p, q, TERMS, s))[0, notch - 1].max() for s in (ab.OUT, ab.BACK))
            assert c["value"] == pytest.approx(peak, rel=EXACT, abs=EXACT)
            moved += abs(c["value"] / nominal[code, notch]["value"] - 1) > 0.01
        if code[:2] in ("C1", "C6"):  # the tubes' fit and what is made: the design as cut
            assert c == nominal[code, notch]
    assert moved >= 3  # the as-built strains are not the nominal ones


def test_a_block_of_zero_terms_gives_the_papers_numbers(files, capsys):
    _, cal_out, err = _run(capsys, "check", files["zero"], "--json")
    _, nom_out, _ = _run(capsys, "check", TABLE1, "--json")
    assert "every term off" in err
    assert json.loads(cal_out) == json.loads(nom_out)  # exactly: zero terms take the paper's solve
    _, a, _ = _run(capsys, "simulate", files["zero"], "--q=-3,1,2.5", "--shape", "--json")
    _, b, _ = _run(capsys, "simulate", TABLE1, "--q=-3,1,2.5", "--shape", "--json")
    a, b = json.loads(a), json.loads(b)
    assert a.pop("calibration")["terms"].startswith("every term off")
    assert a == b


# ------------------------------------------------------------------------------------------ build


def test_build_tracks_and_reports_the_robot_as_built(files, table1, tmp_path):
    import jsonschema

    from cppr_fab.app.build import build
    from cppr_fab.app.design_file import load_design as load

    res = build(load(files["calibrated"]), tmp_path, figures=False, step=False)
    folder = res.folder
    report = json.loads((folder / "report.json").read_text())
    jsonschema.validate(report, json.loads((ROOT / "cppr_fab" / "schema" / "report.schema.json").read_text()))
    assert report["calibration"]["block"] == BLOCK
    assert "| as built (calibration block) | δ_eff = 0.05 mm" in (folder / "report.md").read_text()
    rows = list(csv.DictReader(io.StringIO((folder / "tracking.csv").read_text())))
    qs = sorted({float(r["q_mm"]) for r in rows})
    tr = ab.tracking(table1, qs, TERMS, ab.OUT)
    n = table1.notches.n
    for r in rows:
        i, k = qs.index(float(r["q_mm"])), (n if r["notch"] == "tip" else int(r["notch"]) - 1)
        # tracking.csv holds 6 decimals
        assert float(r["x_mm"]) == pytest.approx(tr.x[i, k], abs=1e-6)
        assert float(r["z_mm"]) == pytest.approx(tr.z[i, k] + table1.base_length, abs=1e-6)
    for end in report["q_range"]["ends"].values():
        x, z, th, tau = _tip(table1, TERMS, end["q"])
        assert (end["tip_x"], end["tip_z"], end["tip_theta"], end["tau_N"]) == pytest.approx(
            (x[0], z[0], th[0], tau[0]), rel=EXACT, abs=EXACT)
    d_file = json.loads((folder / "design.resolved.json").read_text())
    assert d_file["calibration"] == BLOCK
    # the cuts are the cuts as designed: the notch table is the design's
    assert [r["g_outer"] for r in report["notches"]] == [r.g_outer for r in table1.notches.rows]


# ------------------------------------------------------------------------------------------ simulate


@pytest.mark.parametrize("direction", ["out", "back"])
def test_simulate_gives_the_as_built_tip(files, table1, capsys, direction):
    qs = [-3.0, -1.0, 1.0, 2.5]
    _, out, _ = _run(capsys, "simulate", files["calibrated"], "--q=" + ",".join(map(str, qs)), "--json",
                     "--direction", direction)
    res = json.loads(out)
    assert res["calibration"] == {"block": BLOCK, "terms": ab.describe(TERMS), "direction": direction}
    x, z, th, tau = _tip(table1, TERMS, qs, ab.OUT if direction == "out" else ab.BACK)
    for k, r in enumerate(res["results"]):
        assert (r["tip_x_mm"], r["tip_z_mm"], r["tip_angle_deg"], r["tau_N"]) == pytest.approx(
            (x[k], z[k], math.degrees(th[k]), tau[k]), rel=EXACT, abs=EXACT)
    _, text, _ = _run(capsys, "simulate", files["calibrated"], "--q=1", "--direction", direction)
    assert f"as built (moving {direction}): δ_eff = 0.05 mm" in text.splitlines()[1]


def test_simulate_shape_shows_the_hysteresis_band_growing_with_q(files, table1, capsys, tmp_path):
    from cppr_fab.app.calibrate_cli import read_passes

    qs = [0.5, 1.0, 2.0, 2.9]
    png = tmp_path / "band.png"
    _, out, _ = _run(capsys, "simulate", files["calibrated"], "--q=" + ",".join(map(str, qs)), "--shape", "--json",
                     "--figure", png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    bands = [r["hysteresis"] for r in json.loads(out)["results"]]
    xo, zo, _, _ = _tip(table1, TERMS, qs, ab.OUT)
    xb, zb, _, _ = _tip(table1, TERMS, qs, ab.BACK)
    width = np.hypot(xo - xb, zo - zb)
    assert [b["tip_distance_mm"] for b in bands] == pytest.approx(width, rel=EXACT, abs=EXACT)
    assert np.all(np.diff(width) > 0) and width[0] > 0  # the band widens with q (the paper's Fig. 14)
    assert bands[-1]["points_out"][-1]["x_mm"] == pytest.approx(xo[-1], abs=1e-6)  # the points hold 6 decimals
    # as CSV: both passes with calibrate's pass column, read back by calibrate's reader
    _, text, _ = _run(capsys, "simulate", files["calibrated"], "--q=" + ",".join(map(str, qs)), "--shape")
    assert text.splitlines()[0] == "q_mm,notch,x_mm,z_mm,angle_deg,pass"
    q, direction, bases, _ = read_passes(text, table1.notches.n, "band.csv")
    assert list(direction) == [1.0] * 4 + [-1.0] * 4 and list(q) == qs * 2
    assert bases[3, -1, 0] == pytest.approx(ab.tracking(table1, [2.9], TERMS, ab.OUT).x[0, -2], abs=1e-6)
    assert bases[7, -1, 0] == pytest.approx(ab.tracking(table1, [2.9], TERMS, ab.BACK).x[0, -2], abs=1e-6)


def test_without_friction_simulate_shape_has_one_shape(files, capsys):
    _, a, _ = _run(capsys, "simulate", files["clearance_only"], "--q=1,2", "--shape")
    assert a.splitlines()[0] == "q_mm,notch,x_mm,z_mm,angle_deg"
    _, js, _ = _run(capsys, "simulate", files["clearance_only"], "--q=1,2", "--shape", "--json")
    assert all("hysteresis" not in r for r in json.loads(js)["results"])


# ------------------------------------------------------------------------------------------ robots


def _robot(path):
    from cppr_fab.app.robot_file import load_robot
    from cppr_fab.model.robot import resolve_robot

    return resolve_robot(load_robot(path))


@pytest.fixture(scope="module")
def robot(files):
    return _robot(files["robot"])


def _joints(tmp, sets) -> str:
    f = tmp / f"j{len(sets)}_{abs(hash(json.dumps(sets))) % 10**6}.json"
    f.write_text(json.dumps([{"z0_mm": 0.0, "segments": [{"q_mm": q, "theta_deg": 0.0} for q in s]} for s in sets]))
    return str(f)


def test_simulate_joints_uses_each_segments_calibration(files, robot, capsys):
    from cppr_fab.model.robot import pairs_at

    s1, s2 = robot.segments
    rc, out, _ = _run(capsys, "simulate", files["robot"], "--joints", _joints(files["tmp"], [[0.0, 1.2], [0.8, 0.0]]),
                      "--json")
    res = json.loads(out)
    assert [c["block"] if c else None for c in res["calibration"]] == [s.design.extras["calibration"]
                                                                       for s in (s1, s2)]
    t1, t2 = s1.as_built, s2.as_built
    # segment 1 straight: segment 2's plane is the base frame's x-z plane, its notch 1 at its base_length
    x, z, _, _ = _tip(s2.design, t2, [1.2], base=s2.pairs)
    assert res["results"][0]["tip_mm"] == pytest.approx([x[0], 0.0, z[0]], abs=EXACT)
    # segment 1 bent (its coupled pairs, one row of EI_t per joint set), segment 2 straight beyond it
    theta, q = np.zeros((1, 2)), np.array([[0.8, 0.0]])
    p1 = ab.pairs(s1.design, t1, pairs_at(s1, 0, theta, q))
    p1 = dataclasses.replace(p1, EI_t=p1.EI_t[0])  # the same stiffness, one value per notch
    st = ab.solve(p1, [0.8], t1, ab.OUT)
    sh = mech.shape(p1, st, s1.design.tip_length)
    arc1 = s1.design.base_length + st.l.sum() + p1.n * p1.c + s1.design.tip_length
    straight2 = mech.shape(s2.pairs, mech.solve_q(s2.pairs, [0.0]), s2.design.tip_length).z[0, -1]
    ahead = s2.design.base_length - arc1 + straight2  # along segment 1's tip axis
    th = sh.theta[0, -1]
    want = [sh.x[0, -1] + ahead * math.sin(th), 0.0, sh.z[0, -1] + s1.design.base_length + ahead * math.cos(th)]
    assert res["results"][1]["tip_mm"] == pytest.approx(want, abs=1e-8)
    _, nominal, _ = _run(capsys, "simulate", SEC5, "--joints", _joints(files["tmp"], [[0.0, 1.2], [0.8, 0.0]]),
                         "--json")
    assert "calibration" not in json.loads(nominal)
    assert abs(json.loads(nominal)["results"][1]["tip_mm"][0] - want[0]) > 0.05  # the calibration mattered


def test_the_per_joint_set_coupling_solves_row_by_row(robot):
    # the sequential (friction) solve with a transmission stiffness per joint set (EI_t (m, n)) is
    # the one-row solve repeated
    from cppr_fab.model.robot import pairs_at

    s1 = robot.segments[0]
    rng = np.random.default_rng(3)
    m = 7
    theta = np.column_stack([np.zeros(m), rng.uniform(-np.pi, np.pi, m)])
    q = np.column_stack([rng.uniform(*s1.q_range, m), rng.uniform(*robot.segments[1].q_range, m)])
    p = ab.pairs(s1.design, s1.as_built, pairs_at(s1, 0, theta, q))
    both = ab.solve(p, q[:, 0], s1.as_built, ab.BACK)
    for i in range(m):
        one = ab.solve(dataclasses.replace(p, EI_t=p.EI_t[i]), q[i:i + 1, 0], s1.as_built, ab.BACK)
        assert both.kappa[i] == pytest.approx(one.kappa[0], rel=1e-10, abs=1e-13)
        assert both.tau[i] == pytest.approx(one.tau[0], rel=1e-10)


def test_ik_reaches_the_target_with_the_robot_as_built(files, table1, capsys):
    q, theta = -2.0, math.radians(30.0)  # a push: the released first notch and the clearance move the tip 0.7 mm
    x, z, _, _ = _tip(table1, TERMS, [q])
    target = [x[0] * math.cos(theta), x[0] * math.sin(theta), z[0]]
    rc, out, err = _run(capsys, "ik", files["calibrated"], "--tip", ",".join(f"{v:.9f}" for v in target), "--json")
    assert rc == 0 and "as built (moving out)" in err
    res = json.loads(out)
    j = res["joints"]
    qq, th, z0 = j["segments"][0]["q_mm"], math.radians(j["segments"][0]["theta_deg"]), j["z0_mm"]
    x, z, _, _ = _tip(table1, TERMS, [qq])
    got = [x[0] * math.cos(th), x[0] * math.sin(th), z[0] + z0]
    assert got == pytest.approx(target, abs=res["tolerance_mm"])
    xn, zn, _, _ = _tip(table1, ab.AsBuilt(), [qq])
    assert math.dist([xn[0] * math.cos(th), xn[0] * math.sin(th), zn[0] + z0], target) > 0.1  # ≫ the tolerance


# ------------------------------------------------------------------------------------------ calibrate --segment


def test_calibrate_segment_writes_the_calibrated_robot(capsys, tmp_path):
    from cppr_fab.model import calibration as cal

    rr = _robot(SEC5)
    seg = rr.segments[1]
    d, base = seg.design, cal.held_pairs(rr, 1)
    truth = ab.AsBuilt(clearance=0.1, friction=0.1)
    qs = np.linspace(-0.8 * seg.resolved.q, 0.8 * seg.resolved.q, 4)
    rng = np.random.default_rng(0)
    lines = ["q_mm,notch,x_mm,z_mm,pass"]
    for p, s in ((1, ab.OUT), (2, ab.BACK)):
        tr = ab.tracking(d, qs, truth, s, base)
        for i, qi in enumerate(qs):
            for k in range(tr.n):  # the robot base frame, segment 1 straight
                lines.append(f"{float(qi)!r},{k + 1},{tr.x[i, k] + rng.normal(0, 0.05):.6f},"
                             f"{tr.z[i, k] + d.base_length + rng.normal(0, 0.05):.6f},{p}")
    m = tmp_path / "seg2.csv"
    m.write_text("\n".join(lines) + "\n")
    out = tmp_path / "out"
    rc, _, err = _run(capsys, "calibrate", SEC5, m, "-o", out)
    assert rc == 2 and "--segment" in err and not out.exists()
    rc, _, err = _run(capsys, "calibrate", SEC5, m, "--segment", 3, "-o", out)
    assert rc == 2 and "1 … 2" in err and not out.exists()
    rc, printed, _ = _run(capsys, "calibrate", SEC5, m, "--segment", 2, "--fit", "clearance,friction", "-o", out,
                          "--json")
    assert rc == 0
    res = json.loads(printed)
    assert res["segment"] == 2
    for p_ in res["parameters"]:  # the 95 % interval, widened to 99.9 % as in test_calibration.py
        half = p_["stderr"] * student_t.ppf(0.9995, res["degrees_of_freedom"])
        assert abs(p_["value"] - getattr(truth, p_["name"])) <= half
    written = json.loads((out / "sec5_two_segment_nitinol_calibrated.json").read_text())
    assert "calibration" not in written["segments"][0]
    assert written["segments"][1]["calibration"]["friction"] == pytest.approx(res["parameters"][1]["value"])
    assert (out / "sec5_two_segment_nitinol_seg2_calibration" / "calibration.json").is_file()
    again = _robot(out / "sec5_two_segment_nitinol_calibrated.json")  # valid input everywhere
    assert again.segments[0].as_built is None and again.segments[1].as_built.friction > 0


def test_the_robot_report_names_each_calibrated_segment(robot):
    import jsonschema

    from cppr_fab.app.robot_build import robot_report

    rows = robot_report(robot, {}, [])["segments"]
    schema = json.loads((ROOT / "cppr_fab" / "schema" / "robot_report.schema.json").read_text())
    for row, seg in zip(rows, robot.segments):
        jsonschema.validate(row, schema["properties"]["segments"]["items"])
        assert row["calibration"] == {"block": seg.design.extras["calibration"], "terms": ab.describe(seg.as_built)}
    assert all("calibration" not in r for r in robot_report(_robot(SEC5), {}, [])["segments"])


def test_figure_is_refused_where_there_is_no_band_to_draw(files, capsys, tmp_path):
    png = tmp_path / "x.png"
    rc, _, err = _run(capsys, "simulate", files["robot"], "--joints", _joints(files["tmp"], [[0.0, 1.0]]),
                      "--figure", png)
    assert rc == 2 and "--figure" in err and not png.exists()

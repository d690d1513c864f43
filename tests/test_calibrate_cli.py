"""``cppr-fab calibrate`` end to end, its refusals, and the calibration block in simulate/compare.

The measurement is written the way a lab would: compare's CSV columns plus a ``pass`` column,
from a robot with known as-built terms (model/as_built.py) and seeded noise.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from cppr_fab.app import calibrate_cli
from cppr_fab.app.cli import main
from cppr_fab.app.design_file import load_design, parse_design
from cppr_fab.model import as_built as ab
from cppr_fab.model import calibration as cal
from cppr_fab.model.design import resolve
from cppr_fab.model.tracking import robot_length
from helpers import ROOT, uniform_design

TABLE1 = ROOT / "templates" / "table1_nitinol.json"
TRUTH = ab.AsBuilt(clearance=0.08, friction=0.1, depth_offset_outer=0.02, depth_offset_inner=0.02)


def _csv(design, q, terms=TRUTH, noise=0.05, passes=(1, 2), pass_column=True, seed=0) -> str:
    rng = np.random.default_rng(seed)
    lines = ["q_mm,notch,x_mm,z_mm" + (",pass" if pass_column else "")]
    for p in passes:
        tr = ab.tracking(design, q, terms, ab.OUT if p == 1 else ab.BACK)
        for i, qi in enumerate(q):
            for k in range(tr.n):
                # written in the robot base frame, as tracking.csv and compare (docs/frames.md)
                x, z = tr.x[i, k] + rng.normal(0, noise), tr.z[i, k] + design.base_length + rng.normal(0, noise)
                lines.append(f"{float(qi)!r},{k + 1},{x:.6f},{z:.6f}" + (f",{p}" if pass_column else ""))
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="module")
def table1():
    return resolve(load_design(TABLE1)).design


def test_known_parameters_match_the_list_in_the_model():
    assert calibrate_cli.KNOWN == tuple(cal.PARAMETERS)


def test_calibrate_writes_a_calibrated_design_and_the_report(table1, tmp_path, capsys):
    csv = tmp_path / "m.csv"
    csv.write_text(_csv(table1, np.linspace(-2.8, 2.8, 8)))
    out = tmp_path / "out"
    assert main(["calibrate", str(TABLE1), str(csv), "-o", str(out), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    folder = out / "table1_nitinol_calibration"
    res = json.loads((folder / "calibration.json").read_text())
    assert res == printed
    assert (folder / "fig_calibration.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "## Hold-out" in (folder / "calibration.md").read_text()
    vals = {p["name"]: p for p in res["parameters"]}
    for name, want in (("clearance", 0.08), ("friction", 0.1), ("depth_offset", 0.02)):
        lo, hi = vals[name]["ci95"]
        assert lo - 0.5 * (hi - lo) <= want <= hi + 0.5 * (hi - lo)  # ~99.9 % (test_calibration.py says why)
    # the calibrated design is a valid design carrying the fitted terms
    data = json.loads((out / "table1_nitinol_calibrated.json").read_text())
    terms = ab.terms(resolve(parse_design(data)).design)
    assert terms.clearance == vals["clearance"]["value"] and terms.friction == vals["friction"]["value"]
    assert terms.depth_offset_outer == terms.depth_offset_inner == vals["depth_offset"]["value"]
    original = json.loads(TABLE1.read_text())
    assert {k: v for k, v in data.items() if k != "calibration"} == original
    # hold-out: every other q, both passes of the unseen q scored
    h = res["holdout"]
    assert len(h["test"]) == 8 and h["mean_after_share_of_length"] < h["mean_before_share_of_length"]
    # the band: zero at no friction, grows with |q| on each side (both passes simulated anew here)
    band = {b["q_mm"]: b["tip_out_back_mm"] for b in res["hysteresis_band"]}
    fitted = ab.AsBuilt(clearance=vals["clearance"]["value"], friction=vals["friction"]["value"],
                        depth_offset_outer=vals["depth_offset"]["value"], depth_offset_inner=vals["depth_offset"]["value"])
    o, b = (ab.tracking(table1, [2.8], fitted, s) for s in (ab.OUT, ab.BACK))
    assert band[2.8] == pytest.approx(float(np.hypot(o.x[0, -1] - b.x[0, -1], o.z[0, -1] - b.z[0, -1])), rel=1e-9)
    pos = [band[k] for k in sorted(band) if k > 0]
    assert np.all(np.diff(pos) > 0)
    # the in-sample RMS recomputed from the written terms, independently of the command
    L = robot_length(table1)
    conf = res["in_sample"]["configurations"]
    assert [c["pass"] for c in conf] == [1] * 8 + [2] * 8
    assert conf[0]["rms_after_mm"] == pytest.approx(conf[0]["rms_after_share_of_length"] * L)


def test_without_a_pass_column_every_row_is_pass_one(table1, tmp_path):
    text = _csv(table1, np.linspace(-2.5, 2.5, 6), passes=(1,), pass_column=False)
    q, s, bases, lines = calibrate_cli.read_passes(text, table1.notches.n, "m.csv")
    assert np.all(s == ab.OUT) and bases.shape == (6, 10, 2) and lines[0] == 2


def test_the_pass_column_keeps_the_files_line_numbers(table1, tmp_path):
    text = _csv(table1, np.array([-1.0, 1.0]))
    rows = text.splitlines()
    assert rows[25].endswith(",2")
    rows[25] = rows[25].split(",")[0] + ",notch?,0,0,2"  # a bad notch on line 26, a Pass 2 row
    with pytest.raises(Exception) as e:
        calibrate_cli.read_passes("\n".join(rows) + "\n", table1.notches.n, "m.csv")
    assert "line 26, column notch" in str(e.value)


@pytest.mark.parametrize("case,args,named", [
    ("pass", None, "column pass"),
    ("fit", ["--fit", "clearance,stiction"], "stiction"),
    ("fit_twice", ["--fit", "depth_offset,depth_offset_inner"], "--fit"),
    ("missing_notch", None, "lacks notch"),
    ("unreachable", None, "column q_mm"),
    ("too_few", None, "cannot fit"),
])
def test_bad_input_exits_2_naming_it_and_writes_nothing(case, args, named, table1, tmp_path, capsys):
    design = TABLE1
    text = _csv(table1, np.array([-1.0, 1.0, 2.0]))
    if case == "pass":
        text = text.replace(",1\n", ",3\n", 1)
    elif case == "missing_notch":
        text = "\n".join(r for r in text.splitlines() if not r.startswith("2.0,4,")) + "\n"
    elif case == "unreachable":
        text = text.replace("2.0,", "99.0,")
    elif case == "too_few":  # one notch: 2 residuals per q, one q, three terms
        data = uniform_design(1)
        design = tmp_path / "one.json"
        design.write_text(json.dumps(data))
        d1 = resolve(parse_design(data)).design
        text = _csv(d1, np.array([0.1]), passes=(1,))
    csv = tmp_path / "m.csv"
    csv.write_text(text)
    out = tmp_path / "out"
    assert main(["calibrate", str(design), str(csv), "-o", str(out), *(args or [])]) == 2
    err = capsys.readouterr().err
    assert named in err and "Traceback" not in err
    assert not out.exists()


def test_a_calibration_block_outside_the_design_is_refused(tmp_path, capsys):
    data = json.loads(TABLE1.read_text())
    for block, field in (({"clearance_mm": 0.5}, "calibration.clearance_mm"),  # the gap is 0.1 mm
                         ({"friction": 2}, "calibration.friction"),
                         ({"depth_offset_outer_mm": 0.9}, "calibration.depth_offset_outer_mm")):
        f = tmp_path / "d.json"
        f.write_text(json.dumps({**data, "calibration": block}))
        assert main(["check", str(f)]) == 2
        assert field in capsys.readouterr().err


def test_simulate_and_compare_use_the_calibration_block(table1, tmp_path, capsys):
    data = {**json.loads(TABLE1.read_text()), "calibration": ab.to_block(TRUTH)}
    f = tmp_path / "calibrated.json"
    f.write_text(json.dumps(data))
    q = [-2.0, 2.0]
    got = {}
    for direction in ("out", "back"):
        assert main(["simulate", str(f), "--q=-2,2", "--json", "--direction", direction]) == 0
        got[direction] = json.loads(capsys.readouterr().out)["results"]
    for s, key in ((ab.OUT, "out"), (ab.BACK, "back")):
        tr = ab.tracking(table1, q, TRUTH, s)
        assert [r["tip_x_mm"] for r in got[key]] == pytest.approx(tr.x[:, -1].tolist(), abs=1e-12)
    assert main(["simulate", str(TABLE1), "--q=-2,2", "--json", "--direction", "back"]) == 0
    plain = json.loads(capsys.readouterr().out)["results"]
    nominal = ab.tracking(table1, q)
    assert [r["tip_x_mm"] for r in plain] == pytest.approx(nominal.x[:, -1].tolist(), abs=1e-12)
    # compare: the calibrated robot's own points (Pass 1, no noise) are 0 off the calibrated model
    csv = tmp_path / "m.csv"
    csv.write_text(_csv(table1, np.array(q), noise=0.0, passes=(1,), pass_column=False))
    assert main(["compare", str(f), str(csv), "-o", str(tmp_path / "o"), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)["results"]
    assert max(r["rms_error_mm"] for r in res) < 1e-5  # the CSV's 6 decimals
    assert main(["compare", str(TABLE1), str(csv), "-o", str(tmp_path / "o"), "--json"]) == 0
    assert min(r["rms_error_mm"] for r in json.loads(capsys.readouterr().out)["results"]) > 0.01

"""One frame for every command's positions (docs/frames.md): the robot base frame by default, the
paper's notch 1 frame on request.

The independent references: the design file's own notch positions (values.z_bases, the base frame
by definition), the spatial kinematics (multisegment.md: F_1 = Tz(z₀) Rz(θ₁) Tz(b₁)), and
differences worked out by hand — the two frames differ by exactly base_length along z, so a
measurement written in one and compared in the other is off by base_length at every point.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from cppr_fab.app import cli
from cppr_fab.app.cli import main
from cppr_fab.app.design_file import load_design
from cppr_fab.model import frames
from cppr_fab.model.design import resolve
from helpers import ROOT

TABLE1 = ROOT / "templates" / "table1_nitinol.json"
SEC5 = ROOT / "templates" / "sec5_two_segment_nitinol.json"


def _base_length(path=TABLE1) -> float:
    return resolve(load_design(path)).design.base_length


def _json(capsys, argv, code=0):
    assert main(argv) == code
    return json.loads(capsys.readouterr().out)


def test_the_cli_offers_the_model_frames():
    assert cli.FRAMES == frames.FRAMES and frames.DEFAULT == "base"
    p = np.array([[1.0, 2.0, 3.0]])
    assert frames.from_base(p, "notch1", 10.0) == pytest.approx(np.array([[1.0, 2.0, -7.0]]))
    assert frames.to_base(frames.from_base(p, "notch1", 10.0), "notch1", 10.0) == pytest.approx(p)
    assert frames.from_base(p, "base", 10.0) == pytest.approx(p)
    with pytest.raises(ValueError, match="frame must be"):
        frames.origin_z("tip", 1.0)


@pytest.mark.parametrize("frame", ["base", "notch1"])
def test_simulate_q_joints_and_ik_give_one_tip(frame, tmp_path, capsys):
    """The issue's case: Table I at q = 2.95 — simulate --q, simulate --joints and ik agree."""
    b = _base_length()
    sim = _json(capsys, ["simulate", str(TABLE1), "--q=2.95", "--json", "--frame", frame])
    assert sim["frame"] == frame
    r = sim["results"][0]
    joints = tmp_path / "j.json"
    joints.write_text(json.dumps([{"z0_mm": 0.0, "segments": [{"q_mm": 2.95, "theta_deg": 0.0}]}]))
    spatial = _json(capsys, ["simulate", str(TABLE1), "--joints", str(joints), "--json", "--frame", frame])
    assert spatial["frame"] == frame
    tip = spatial["results"][0]["tip_mm"]
    # one model, two paths (planar eq 13 + base_length, and the 4×4 composition): round-off apart
    assert [r["tip_x_mm"], 0.0, r["tip_z_mm"]] == pytest.approx(tip, abs=1e-9)
    assert tip[2] == pytest.approx(60.9053 - (b if frame == "notch1" else 0.0), abs=5e-5)  # the number
    T = np.array(spatial["results"][0]["tip_frame"])
    assert T[:3, 3] == pytest.approx(tip, abs=1e-12)
    assert spatial["results"][0]["centreline_mm"][0] == pytest.approx([0.0, 0.0, -b if frame == "notch1" else 0.0])
    # simulate's tip fed to ik (rounded to the 4 decimals a table shows) is reached, in the same frame
    target = ",".join(f"{v:.4f}" for v in tip)
    ik = _json(capsys, ["ik", str(TABLE1), "--tip", target, "--json", "--frame", frame])
    assert ik["frame"] == frame and ik["reachable"] and ik["residual_mm"] <= 1e-4
    assert ik["tip_mm"] == pytest.approx(tip, abs=1e-4)


def test_tables_name_their_frame(tmp_path, capsys):
    assert main(["simulate", str(TABLE1), "--q=1"]) == 0
    assert capsys.readouterr().out.splitlines()[0].startswith("positions in the robot base frame")
    assert main(["simulate", str(TABLE1), "--q=1", "--frame", "notch1"]) == 0
    assert capsys.readouterr().out.splitlines()[0].startswith("positions in the notch 1 frame")
    joints = tmp_path / "j.json"
    joints.write_text(json.dumps([{"z0_mm": 0.0, "segments": [{"q_mm": 0.0}, {"q_mm": 0.0}]}]))
    assert main(["simulate", str(SEC5), "--joints", str(joints)]) == 0
    assert capsys.readouterr().out.splitlines()[0].startswith("positions in the robot base frame")
    assert main(["ik", str(TABLE1), "--tip", "0,0,64"]) in (0, 1)
    assert "(base frame)" in capsys.readouterr().out


def test_joints_frames_differ_by_segment_1s_base_length(tmp_path, capsys):
    """A robot: every position of --frame notch1 is the base frame's moved by b₁, directions kept."""
    joints = tmp_path / "j.json"
    joints.write_text(json.dumps([{"z0_mm": 4.0, "segments": [{"q_mm": 0.5, "theta_deg": 30},
                                                              {"q_mm": -1.0, "theta_deg": 200}]}]))
    base = _json(capsys, ["simulate", str(SEC5), "--joints", str(joints), "--json"])["results"][0]
    n1 = _json(capsys, ["simulate", str(SEC5), "--joints", str(joints), "--json", "--frame", "notch1"])["results"][0]
    b1 = json.loads(SEC5.read_text())["segments"][0]["base_length"]
    up = np.array([0.0, 0.0, b1])
    assert np.array(n1["tip_mm"]) + up == pytest.approx(base["tip_mm"], abs=1e-12)
    assert np.array(n1["centreline_mm"]) + up == pytest.approx(np.array(base["centreline_mm"]), abs=1e-12)
    assert n1["tip_direction"] == base["tip_direction"]
    for a, c in zip([n1["tip_frame"]] + [s["tip_frame"] for s in n1["segments"]],
                    [base["tip_frame"]] + [s["tip_frame"] for s in base["segments"]]):
        a, c = np.array(a), np.array(c)
        assert np.array_equal(a[:3, :3], c[:3, :3]) and a[:3, 3] + up == pytest.approx(c[:3, 3], abs=1e-12)
    # the base frame's first centreline point is the robot base at z0 (multisegment.md: F_base = Tz(z0))
    assert base["centreline_mm"][0] == [0.0, 0.0, 4.0]


@pytest.mark.parametrize("frame", ["base", "notch1"])
def test_shape_compare_round_trip_in_each_frame(frame, tmp_path, capsys):
    assert main(["simulate", str(TABLE1), "--q=-1,0,2.5", "--shape", "--frame", frame]) == 0
    measured = tmp_path / "m.csv"
    measured.write_text(capsys.readouterr().out)
    res = _json(capsys, ["compare", str(TABLE1), str(measured), "-o", str(tmp_path / "o"), "--json", "--frame", frame])
    assert res["frame"] == frame
    for r in res["results"]:
        assert r["rms_error_mm"] <= 1e-6 and r["tip_error_mm"] <= 1e-6  # 6 decimals written
    # compared in the other frame, every point is exactly base_length off
    other = "notch1" if frame == "base" else "base"
    res = _json(capsys, ["compare", str(TABLE1), str(measured), "-o", str(tmp_path / "o"), "--json", "--frame", other])
    b = _base_length()
    for r in res["results"]:
        assert r["rms_error_mm"] == pytest.approx(b, abs=1e-6)
        assert np.allclose(r["notch_error_mm"], b, atol=1e-6) and r["tip_error_mm"] == pytest.approx(b, abs=1e-6)


def test_shape_csv_in_the_base_frame_is_the_design_files_z():
    """--shape at q = 0: the notch bases sit at the design file's z_j (values.z_bases)."""
    from cppr_fab.app.tracking_io import read_measured_csv
    import io
    import contextlib

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["simulate", str(TABLE1), "--q=0", "--shape"]) == 0
    d = resolve(load_design(TABLE1)).design
    m = read_measured_csv(buf.getvalue(), d.notches.n)
    assert m.bases[0, :, 1] == pytest.approx(d.notches.z_bases(d.base_length), abs=1e-6)
    assert m.bases[0, :, 0] == pytest.approx(0.0, abs=1e-12)


def test_bad_frame_is_refused(capsys):
    with pytest.raises(SystemExit) as e:
        main(["simulate", str(TABLE1), "--q=1", "--frame", "tip"])
    assert e.value.code == 2 and "--frame" in capsys.readouterr().err


def test_report_range_ends_are_in_the_base_frame():
    """report.json q_range.ends: the tips at the range ends, where simulate --joints (the 4×4
    composition from the robot base) puts them."""
    from cppr_fab import checks
    from cppr_fab.model import kinematics as kin
    from cppr_fab.model.robot import resolve_robot, robot_of

    res = resolve(load_design(TABLE1))
    ends = checks.q_range_to_json(res)["ends"]
    rr = resolve_robot(robot_of(res.design))
    for e in ends.values():
        tip = kin.forward(rr, kin.joints(0.0, [[e["q"]]], [[0.0]])).tip_position[0]
        assert [e["tip_x"], e["tip_z"]] == pytest.approx([tip[0], tip[2]], abs=1e-9)


def test_batch_joints_follow_the_frame(tmp_path, capsys):
    """A .csv joints batch: its tips in the notch 1 frame are the base frame's moved by b₁."""
    f = tmp_path / "j.csv"
    f.write_text("z0_mm,q1_mm,theta1_deg,q2_mm,theta2_deg\n0,0.5,30,-1,200\n3,-1,0,2,90\n")
    assert main(["simulate", str(SEC5), "--joints", str(f), "--json"]) == 0
    base = [json.loads(ln) for ln in capsys.readouterr().out.splitlines()]
    assert main(["simulate", str(SEC5), "--joints", str(f), "--json", "--frame", "notch1"]) == 0
    n1 = [json.loads(ln) for ln in capsys.readouterr().out.splitlines()]
    b1 = json.loads(SEC5.read_text())["segments"][0]["base_length"]
    for a, c in zip(n1, base):
        assert np.array(a["tip_mm"]) + [0.0, 0.0, b1] == pytest.approx(c["tip_mm"], abs=2e-6)  # 6 decimals
        assert a["tip_direction"] == c["tip_direction"]

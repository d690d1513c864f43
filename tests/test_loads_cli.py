"""``simulate --load/--gravity`` and ``stiffness`` (app/loads_cli.py): results, bounds, exit codes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cppr_fab.app.cli import main
from helpers import ROOT

T1 = str(ROOT / "templates" / "table1_nitinol.json")
NO_DENSITY = str(ROOT / "templates" / "design1_square_base_first.json")


def test_simulate_under_a_tip_load_json(capsys):
    assert main(["simulate", T1, "--q", "1.5", "--load", "tip:0.1,0,0", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    r = out["results"][0]
    assert out["frame"].startswith("base")
    # the unloaded tip plus the deflection is the loaded tip; plain simulate gives the unloaded tip
    # in the same base frame
    assert main(["simulate", T1, "--q", "1.5", "--json"]) == 0
    un = json.loads(capsys.readouterr().out)
    assert un["frame"] == "base"
    tip0 = np.array([un["results"][0]["tip_x_mm"], 0.0, un["results"][0]["tip_z_mm"]])
    assert np.allclose(np.array(r["tip_mm"]) - r["deflection_mm"], tip0, atol=1e-9)
    assert r["deflection_mm"][0] > 0  # pushed toward +x
    assert r["base_reaction"]["force_N"] == [-0.1, -0.0, -0.0]
    assert len(r["notch_peak_strain"]) == 10


def test_load_past_the_capacity_is_exit_1(capsys):
    assert main(["simulate", T1, "--q", "1.5", "--load", "tip:5,0,0"]) == 1
    assert "strain_max" in capsys.readouterr().err


@pytest.mark.parametrize("argv, words", [
    (["--load", "tip:nan,0,0"], "finite"),
    (["--load", "tip:inf,0,0"], "finite"),
    (["--load", "tip:a,b,c"], "numbers"),
    (["--load", "tip:1,0"], "3 or 6"),
    (["--load", "tip:1,0,0,0"], "3 or 6"),
    (["--load", "at:-1:1,0,0"], "0 ≤ S"),
    (["--load", "at:1e3:1,0,0"], "outside the robot"),
    (["--load", "at:x:1,0,0"], "arc length"),
    (["--load", "side:1,0,0"], "tip:FX"),
    (["--load", "tip:1e5,0,0"], "±10000 N"),
    (["--gravity", "0,0"], "3 numbers"),
    (["--gravity", "0,0,1e4"], "1000"),
    (["--load", "tip:1,0,0", "--elements", "0"], "1-64"),
    (["--load", "tip:1,0,0", "--actuator-stiffness", "-3"], "--actuator-stiffness"),
    (["--load", "tip:1,0,0", "--shape"], "--shape"),
])
def test_bad_load_options_exit_2_naming_the_option(capsys, tmp_path, monkeypatch, argv, words):
    before = set(tmp_path.iterdir())
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", T1, "--q", "1"] + argv) == 2
    err = capsys.readouterr().err
    assert words in err
    assert any(o in err for o in ("--load", "--gravity", "--elements", "--actuator", "--shape"))
    assert set(tmp_path.iterdir()) == before  # nothing written


def test_gravity_without_density_exit_2(capsys):
    assert main(["simulate", NO_DENSITY, "--q", "1", "--gravity", "0,0,-9.81"]) == 2
    assert "density_g_cm3" in capsys.readouterr().err
    assert main(["stiffness", NO_DENSITY, "--gravity", "0,0,-9.81"]) == 2
    assert "density_g_cm3" in capsys.readouterr().err


def test_stiffness_json(capsys):
    assert main(["stiffness", T1, "--q", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    C = np.array(out["compliance"]["matrix"])
    assert C.shape == (6, 6)
    assert np.allclose(C, C.T, rtol=0, atol=1e-6 * np.abs(C).max())
    k = out["principal_stiffness_N_mm"]
    assert k == sorted(k) and k[0] > 0
    dirs = [c["direction"] for c in out["capacity"]]
    assert dirs == ["+x", "-x", "+y", "-y", "+z", "-z"]
    for c in out["capacity"]:
        assert c["warn_N"] is None or c["fail_N"] is None or c["warn_N"] <= c["fail_N"]


def test_stiffness_bad_q(capsys):
    assert main(["stiffness", T1, "--q", "1,2"]) == 2
    assert "--q" in capsys.readouterr().err
    assert main(["stiffness", T1, "--q", "nan"]) == 2


def test_stiffness_of_a_robot_needs_joints(capsys, tmp_path):
    robot = str(ROOT / "templates" / "sec5_two_segment_nitinol.json")
    assert main(["stiffness", robot]) == 2
    assert "--joints" in capsys.readouterr().err
    j = tmp_path / "j.json"
    j.write_text(json.dumps([{"z0_mm": 0, "segments": [{"q_mm": 0.5, "theta_deg": 0}, {"q_mm": 1, "theta_deg": 30}]}]))
    assert main(["stiffness", robot, "--joints", str(j), "--json", "--no-capacity"]) == 0
    out = json.loads(capsys.readouterr().out)
    C = np.array(out["results"][0]["compliance"])
    assert C.shape == (6, 6) and np.allclose(C, C.T, rtol=0, atol=1e-6 * np.abs(C).max())


def test_loads_on_a_robot_batch_are_refused(capsys, tmp_path):
    """A robot under load takes a JSON joints file (tests/test_robot_loads.py); a .csv batch is
    evaluated unloaded only: exit 2 naming --joints."""
    robot = str(ROOT / "templates" / "sec5_two_segment_nitinol.json")
    j = tmp_path / "j.csv"
    j.write_text("z0_mm,q1_mm,theta1_deg,q2_mm,theta2_deg\n0,0,0,0,0\n")
    assert main(["simulate", robot, "--joints", str(j), "--load", "tip:0.1,0,0"]) == 2
    assert "--joints" in capsys.readouterr().err


def test_stiffness_help_and_no_numpy_at_start_up():
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "cppr_fab", "stiffness", "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "usage: cppr-fab stiffness" in r.stdout
    code = "import sys, cppr_fab.app.cli; print('numpy' in sys.modules)"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.stdout.strip() == "False"

"""A robot's load capacity along its tip frame (checks/robot_capacity.py) and ``stiffness --joints``
(app/loads_cli.py), against fresh (cold-started) robot solves at the reported loads and the single
pair's capacity search (checks/load_capacity.py: another solver, Broyden load paths)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cppr_fab.app.cli import main
from cppr_fab.app.robot_file import load_robot
from cppr_fab.checks import load_capacity as lc
from cppr_fab.checks import robot_capacity as rc
from cppr_fab.model import loads as ld
from cppr_fab.model import robot_loads as rl
from cppr_fab.model import robot_response as rresp
from cppr_fab.model import statics as stx
from cppr_fab.model.robot import resolve_robot
from tests.helpers import ROOT

SEC5 = str(ROOT / "templates" / "sec5_two_segment_nitinol.json")
T1 = str(ROOT / "templates" / "table1_nitinol.json")
NO_DENSITY = str(ROOT / "templates" / "design1_square_base_first.json")
# the robot search pins a crossing to RTOL = 1e-6 of the load, the pair's to 1e-7; their solves
# agree to 1e-12 (tests/test_robot_loads.py): 3e-6 covers both brackets
AGREE = 3e-6


def _peak_ratio(su, u, f, g=None):
    """The largest strain_design ratio over the segments of a cold-started robot solve at f·u."""
    case = ld.LoadCase(points=(ld.PointLoad(force=tuple(f * np.asarray(u))),), gravity=g)
    return rc.ratios(su, rresp.respond(su, case))["strain_design"]


@pytest.fixture(scope="module")
def sec5_su():
    rr = resolve_robot(load_robot(SEC5))
    return rl.setup(rr, 2.0, [1.0, 1.0], [0.0, np.radians(60)])


@pytest.mark.parametrize("name", ["+x", "-x"])  # −x: the linear estimate overshoots onto another branch
def test_two_segment_warning_load_is_where_the_peak_strain_reaches_eps_fs(sec5_su, name):
    """At the reported warning load a fresh robot solve's peak strain (every segment, its own ε_FS)
    is ε_FS to the search's tolerance; at 0.99 × it is below; the failure load follows it."""
    (_, u), = [a for a in rc.tip_axes(sec5_su) if a[0] == name]
    c = rc.capacity(sec5_su, u)
    assert c.warn is not None and c.fail is not None and c.warn < c.fail
    # the ratio's slope is O(1) per share of the load: a bracket of RTOL of it moves the ratio ~RTOL
    assert _peak_ratio(sec5_su, u, c.warn) == pytest.approx(1.0, abs=10 * rc.RTOL)
    assert _peak_ratio(sec5_su, u, 0.99 * c.warn) < 1.0
    if c.governing == "strain_max":  # the failure load: the peak strain at the smaller ε_max
        case = ld.LoadCase(points=(ld.PointLoad(force=tuple(c.fail * u)),))
        r = rresp.respond(sec5_su, case)
        assert rc.ratios(sec5_su, r)["strain_max"] == pytest.approx(1.0, abs=10 * rc.RTOL)


@pytest.fixture(scope="module")
def one_segment():
    rr = resolve_robot(load_robot(T1))
    d = rr.segments[0].design
    su = rl.setup(rr, 0.0, [1.0], [0.0])
    return rr, d, su


def test_one_segment_robot_capacity_is_the_single_pair_capacity_and_gravity_shifts_it(one_segment):
    """A one-segment robot under gravity along its tip's −x: its ±x capacities equal the single
    pair's (same gravity); against the pull of g (+x) they are higher than without gravity, along it
    (−x) lower."""
    rr, d, su = one_segment
    ch = stx.chain(d, 1.0)
    ax = dict(rc.tip_axes(su))
    g = tuple(-500.0 * ax["+x"])  # m/s²: a weight of ~0.1 N, far above the tolerances
    base = ld.LoadCase(gravity=g)
    ref = {r["direction"]: r for r in lc.tip_frame_capacities(d, ch, base)[0]}
    plain = {r["direction"]: r for r in lc.tip_frame_capacities(d, ch)[0]}
    for name in ("+x", "-x"):
        c = rc.capacity(su, dict(rc.tip_axes(su, base))[name], base)
        want = ref[name]
        assert c.governing == want["governing"]
        assert c.warn == pytest.approx(want["warn_N"], rel=AGREE)
        assert c.fail == pytest.approx(want["fail_N"], rel=AGREE)
        for k in lc.RATIO_LIMITS:
            if want["limits_N"][k] is None:
                assert c.limits[k] is None
            else:
                assert c.limits[k] == pytest.approx(want["limits_N"][k], rel=AGREE)
        sign = 1 if name == "+x" else -1
        assert sign * (c.warn - plain[name]["warn_N"]) > 1e-3 * plain[name]["warn_N"]
        assert sign * (c.fail - plain[name]["fail_N"]) > 1e-3 * plain[name]["fail_N"]


def test_stiffness_joints_prints_the_capacity(capsys, tmp_path, monkeypatch, one_segment):
    """``stiffness ROBOT --joints`` gives each joint set's capacity rows (here ±y, the cheap ones, to
    keep the test short; the command does all six) equal to the single pair's."""
    rr, d, su = one_segment
    full = rc.tip_axes
    monkeypatch.setattr(rc, "tip_axes", lambda su, base=None: [a for a in full(su, base) if a[0][1] == "y"])
    j = tmp_path / "j.json"
    j.write_text(json.dumps([{"segments": [{"q_mm": 1.0}]}]))
    assert main(["stiffness", T1, "--joints", str(j), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    caps = out["results"][0]["capacity"]
    ref = {r["direction"]: r for r in lc.tip_frame_capacities(d, stx.chain(d, 1.0))[0]}
    assert [c["direction"] for c in caps] == ["+y", "-y"] and out["capacity_rtol"] == rc.RTOL
    for c in caps:
        assert c["governing"] == ref[c["direction"]]["governing"]
        assert c["fail_N"] == pytest.approx(ref[c["direction"]]["fail_N"], rel=AGREE)
    assert main(["stiffness", T1, "--joints", str(j)]) == 0
    text = capsys.readouterr().out
    assert "capacity along the tip frame" in text and "+y" in text


@pytest.mark.parametrize("argv,words", [
    (["--gravity", "0,0,nan"], "--gravity"),
    (["--gravity", "0,0,-9.81", "--no-capacity"], "--gravity"),
    (["--actuator-stiffness", "100"], "--actuator-stiffness"),
    (["--elements", "0"], "--elements"),
])
def test_bad_robot_stiffness_options_exit_2(capsys, tmp_path, argv, words):
    j = tmp_path / "j.json"
    j.write_text(json.dumps([{"segments": [{"q_mm": 0.5}]}]))
    assert main(["stiffness", T1, "--joints", str(j)] + argv) == 2
    err = capsys.readouterr()
    assert words in err.err and err.out == ""


def test_robot_stiffness_gravity_needs_density_and_no_capacity_needs_joints(capsys, tmp_path):
    j = tmp_path / "j.json"
    j.write_text(json.dumps([{"segments": [{"q_mm": 0.5}]}]))
    assert main(["stiffness", NO_DENSITY, "--joints", str(j), "--gravity", "0,0,-9.81"]) == 2
    assert "density_g_cm3" in capsys.readouterr().err
    assert main(["stiffness", T1, "--no-capacity"]) == 2
    assert "--no-capacity" in capsys.readouterr().err


def test_one_segment_robot_tip_pull_stays_on_its_branch(one_segment):
    """A pull along the tip's +z: long march steps converge onto another branch of equilibria (the
    strain jumps ×20 at ~27 N with the guards off); the search must stay on the path the single
    pair's search follows (126.6 N warning, 1307 N strain_max on Table I at q = 1 mm)."""
    rr, d, su = one_segment
    want = {r["direction"]: r for r in lc.tip_frame_capacities(d, stx.chain(d, 1.0))[0]}["+z"]
    c = rc.capacity(su, dict(rc.tip_axes(su))["+z"])
    assert c.governing == want["governing"]
    assert c.warn == pytest.approx(want["warn_N"], rel=AGREE)
    assert c.fail == pytest.approx(want["fail_N"], rel=AGREE)

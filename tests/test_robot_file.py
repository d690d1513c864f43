"""Multi-segment design files and the robot CLI (simulate --joints, ik, check, design)."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from cppr_fab.app.cli import main
from cppr_fab.app.design_file import parse_design
from cppr_fab.app.robot_file import parse_robot
from cppr_fab.model.errors import DesignError
from cppr_fab.model.robot import resolve_robot

from helpers import ROOT, printed_robot, template

SEC5 = ROOT / "templates" / "sec5_two_segment_nitinol.json"


@pytest.fixture(scope="module")
def sec5():
    return resolve_robot(parse_robot(template("sec5_two_segment_nitinol")))


def _problems(data) -> list[str]:
    with pytest.raises(DesignError) as e:
        parse_robot(data)
    return [str(p) for p in e.value.problems]


# --------------------------------------------------------------------------- design file


def test_template_is_the_papers_robot(sec5):
    segs = [s.design for s in sec5.segments]
    assert [(d.outer.od, d.outer.wall, d.inner.od, d.inner.wall) for d in segs] == [
        (4.02, 0.16, 3.5, 0.15), (3.0, 0.1, 2.088, 0.122)]
    assert all(d.cut == "radial" and d.fabrication.method == "laser" for d in segs)
    assert 2 * segs[1].inner.section.inner_half_extent == pytest.approx(1.844, abs=1e-12)
    assert sec5.robot.z0_range == (0.0, 20.0)
    assert segs[0].strain_design == 0.012 and segs[1].strain_design == 0.02  # per-segment override


def test_one_segment_file_is_the_flat_design():
    flat = template("table1_nitinol")
    shared = {k: flat[k] for k in ("format", "name", "description", "section", "material", "fabrication",
                                   "strain_design") if k in flat}
    own = {k: v for k, v in flat.items() if k not in shared}
    robot = parse_robot({**shared, "segments": [own]})
    assert robot.m == 1 and robot.segments[0].design == parse_design(flat)


def test_one_segment_file_builds_identical_files(tmp_path):
    flat = template("table1_nitinol")
    shared = {k: flat[k] for k in ("format", "name", "description", "section", "material", "fabrication",
                                   "strain_design") if k in flat}
    own = {k: v for k, v in flat.items() if k not in shared}
    a, b = tmp_path / "flat.json", tmp_path / "seg.json"
    a.write_text(json.dumps(flat))
    b.write_text(json.dumps({**shared, "segments": [own]}))
    assert main(["build", "--no-step", str(a), "-o", str(tmp_path / "A"), "-q", "--no-figures"]) in (0, 1)
    assert main(["build", "--no-step", str(b), "-o", str(tmp_path / "B"), "-q", "--no-figures"]) in (0, 1)
    # DIR/<name> is a link to a hidden version folder (random name): compare through the links
    fa, fb = ([p.relative_to(d) for link in sorted(d.iterdir()) if not link.name.startswith(".")
               for p in sorted(link.iterdir())] for d in (tmp_path / "A", tmp_path / "B"))
    assert fa == fb and fa
    for rel in fa:
        assert (tmp_path / "A" / rel).read_bytes() == (tmp_path / "B" / rel).read_bytes(), rel


def test_nesting_is_validated_with_the_field():
    d = template("sec5_two_segment_nitinol")
    d["segments"][1]["outer_tube"]["od"] = 3.3  # pair 1's inner bore is 3.2 mm
    assert any(p.startswith("segments[1].outer_tube.od") and "nest" in p for p in _problems(d))


@pytest.mark.parametrize("shape", ["square", "hexagon"])
def test_a_laser_robot_of_non_circular_tubes_is_refused_naming_the_method(shape, tmp_path, capsys):
    """The laser files lay a transmission cut out by the removed perimeter of a cut across flats,
    which a flat cut turned onto the corners is not: a laser-cut square or hexagonal robot is refused
    at the file (exit 2, naming fabrication.method); one segment (no transmission) keeps every section."""
    d = printed_robot(shape)
    d["fabrication"] = {"method": "laser", "cut": "flat"}
    probs = _problems(d)
    assert any(p.startswith("fabrication.method:") and "circular tubes" in p and shape in p for p in probs), probs
    f = tmp_path / "robot.json"
    f.write_text(json.dumps(d))
    assert main(["check", str(f)]) == 2
    assert "fabrication.method: a laser-cut robot of more than one segment needs circular tubes" in capsys.readouterr().err
    one = copy.deepcopy(d)
    one["segments"] = one["segments"][:1]  # one segment: no transmission, any section
    assert not any(p.startswith("fabrication.method:") for p in _safe_problems(one))


@pytest.mark.parametrize("shape", ["square", "hexagon"])
def test_a_printed_robot_of_square_or_hexagonal_tubes_is_accepted(shape, tmp_path, capsys):
    """Printed (flat cuts), its transmission is modelled by the exact polygon pair sections: the
    file parses, and `check` runs every cross-segment check with no FAIL."""
    d = printed_robot(shape)
    assert not _safe_problems(d)
    f = tmp_path / "robot.json"
    f.write_text(json.dumps(d))
    assert main(["check", str(f)]) == 0
    out = capsys.readouterr().out
    assert "FAIL" not in out
    for code in ("C704", "C705", "C706", "C707"):
        assert f"PASS {code}" in out, code


def _safe_problems(data) -> list[str]:
    try:
        parse_robot(data)
    except DesignError as e:
        return [str(p) for p in e.problems]
    return []


def test_segment_problems_name_the_segment():
    d = template("sec5_two_segment_nitinol")
    d["segments"][1]["outer_tube"]["wall"] = 2.0
    d["segments"][0]["colour"] = "red"
    d["segments"][0]["transmission"] = {}
    probs = _problems(d)
    assert any(p.startswith("segments[0].colour") and "unknown key" in p for p in probs)
    d["segments"][0].pop("colour")
    probs = _problems(d)
    assert any(p.startswith("segments[1].outer_tube.wall") for p in probs)
    assert any(p.startswith("segments[0].transmission") for p in probs)


@pytest.mark.parametrize("key,value", [("h", 0.0), ("gap", -1.0), ("step_deg", 50), ("share_max", 2.0)])
def test_transmission_bounds(key, value):
    d = template("sec5_two_segment_nitinol")
    d["segments"][1]["transmission"][key] = value
    assert any(p.startswith(f"segments[1].transmission.{key}") for p in _problems(d))


def test_cli_bad_robot_file_exits_2_naming_the_field(tmp_path, capsys):
    d = template("sec5_two_segment_nitinol")
    d["segments"][1]["outer_tube"]["od"] = 3.3
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(d))
    assert main(["check", str(f)]) == 2
    assert "segments[1].outer_tube.od" in capsys.readouterr().err


# --------------------------------------------------------------------------- CLI


def test_simulate_joints_json(tmp_path, capsys):
    joints = [{"z0_mm": 0, "segments": [{"q_mm": 0, "theta_deg": 0}, {"q_mm": 0, "theta_deg": 0}]},
              {"z0_mm": 5, "segments": [{"q_mm": 0.5, "theta_deg": 30}, {"q_mm": -1.0, "theta_deg": 200}]}]
    f = tmp_path / "j.json"
    f.write_text(json.dumps(joints))
    assert main(["simulate", str(SEC5), "--joints", str(f), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)["results"]
    assert len(res) == 2
    assert res[0]["tip_mm"][:2] == [0.0, 0.0] and res[0]["tip_direction"] == [0.0, 0.0, 1.0]
    for r in res:
        T = np.array(r["tip_frame"])
        assert T.shape == (4, 4) and np.allclose(T[:3, 3], r["tip_mm"]) and np.allclose(T[:3, 2], r["tip_direction"])
        assert len(r["segments"]) == 2 and all({"tip_frame", "tau_N", "peak_strain"} <= set(s) for s in r["segments"])
        assert np.allclose(r["centreline_mm"][-1], r["tip_mm"])
        assert r["centreline_mm"][0] == [0.0, 0.0, r["joints"]["z0_mm"]]
    assert res[1]["segments"][0]["tau_N"] > 0 > res[1]["segments"][1]["tau_N"]


def test_simulate_joints_rejects_bad_entries(tmp_path, capsys):
    f = tmp_path / "j.json"
    f.write_text(json.dumps([{"z0_mm": 0, "segments": [{"q_mm": "x"}]}]))
    assert main(["simulate", str(SEC5), "--joints", str(f)]) == 2
    assert "joints[0].segments" in capsys.readouterr().err
    assert main(["simulate", str(SEC5), "--q", "1"]) == 2  # --q is for one tube pair


def test_ik_cli_round_trip(tmp_path, capsys):
    target = "12.5,-3.0,150.0"
    assert main(["ik", str(SEC5), "--tip", target, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["reachable"] and out["residual_mm"] <= 1e-6
    f = tmp_path / "j.json"
    f.write_text(json.dumps([out["joints"]]))
    assert main(["simulate", str(SEC5), "--joints", str(f), "--json"]) == 0
    tip = json.loads(capsys.readouterr().out)["results"][0]["tip_mm"]
    # the joints are printed with 17 significant digits: the tip comes back to the solver's residual
    assert np.linalg.norm(np.array(tip) - [12.5, -3.0, 150.0]) <= 1e-6


def test_ik_cli_unreachable_exits_1_with_the_nearest_point(capsys):
    assert main(["ik", str(SEC5), "--tip", "0,0,400", "--json"]) == 1
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    assert not out["reachable"] and "nearest_reachable_mm" in out
    assert "nearest reachable point" in captured.err
    assert main(["ik", str(SEC5), "--tip", "1,2"]) == 2
    assert main(["ik", str(SEC5), "--tip", "1,2,3", "--direction", "0,0,0"]) == 2


def test_check_robot_template_passes(capsys):
    assert main(["check", str(SEC5), "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert {r["segment"] for r in rows} == {1, 2, None}
    assert {r["code"] for r in rows if r["segment"] is None} >= {"C701", "C702", "C703", "C704", "C705", "C706", "C707"}
    assert not any(r["code"].startswith("C80") for r in rows)  # no loads block: no load checks


def test_segment_copy_is_independent():
    d = template("sec5_two_segment_nitinol")
    e = copy.deepcopy(d)
    parse_robot(d)
    assert d == e  # parsing never mutates the caller's data


def test_design_writes_a_robot_file_that_loads_as_the_same_robot(tmp_path, sec5, capsys):
    assert main(["design", str(SEC5), "-o", str(tmp_path)]) == 0
    out = tmp_path / "sec5_two_segment_nitinol.json"
    assert "transmission: " in capsys.readouterr().out
    data = json.loads(out.read_text())
    assert all("notches" in s and "target" not in s for s in data["segments"])
    again = resolve_robot(parse_robot(data))
    for a, b in zip(sec5.segments, again.segments):
        assert a.design.notches == b.design.notches
        assert a.pattern == b.pattern
        # the table's design point (pull to ε_FS) is the target's design point to round-off
        assert np.allclose(a.q_range, b.q_range, rtol=0, atol=1e-9)
    assert main(["check", str(out)]) == 0


@pytest.mark.parametrize("shape,g", [("circle", 50.0), ("circle", 4.7), ("square", 3.2), ("hexagon", 9.0)])
def test_a_given_transmission_cut_deeper_than_the_tube_is_refused(shape, g, tmp_path, capsys):
    """A design file's g_outer past the deepest cut (bridges one wall thick: 4.612 mm of arc on sec5's
    3.0/0.1 mm circle, e − wall/2 = 3.1 mm on the printed 7.0/0.8 mm square) is refused naming the
    field and its range, exit 2 — it used to give a negative area (circle) or a traceback (square)."""
    from helpers import printed_robot

    data = template("sec5_two_segment_nitinol") if shape == "circle" else printed_robot(shape)
    data["segments"][1]["transmission"]["g_outer"] = g
    f = tmp_path / "robot.json"
    f.write_text(json.dumps(data))
    assert main(["check", str(f)]) == 2
    err = capsys.readouterr().err
    assert "segments[1].transmission.g_outer" in err and "0 (uncut) to" in err and "Traceback" not in err, err
    if shape == "circle":
        assert "to 4.61239 mm" in err  # 2 r₁ (π/2 − wall/(2 r₁)) = 3.0 (π/2 − 0.1/3.0)

"""Robot files' ``loads``/``requirements`` and their C801–C805 checks (checks/robot_load_cases.py)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from cppr_fab.app.cli import main
from cppr_fab.app.design_file import parse_design
from cppr_fab.app.robot_file import parse_robot
from cppr_fab.checks import loads as single_loads
from cppr_fab.checks import robot_load_cases as rlc
from cppr_fab.checks.actuation import sweep
from cppr_fab.checks.rules import DEFAULT_SETTINGS
from cppr_fab.model import robot_loads as rl
from cppr_fab.model import robot_response as rresp
from cppr_fab.model.design import resolve
from cppr_fab.model.errors import DesignError
from cppr_fab.model.robot import resolve_robot
from cppr_fab.model.workspace import sample_joints
from cppr_fab.report.check_lines import check_line

from helpers import ROOT, template, with_load_blocks

SEC5 = "sec5_two_segment_nitinol"
LIGHT = {"name": "light", "tip_force_N": [0.02, 0.0, 0.0]}
HEAVY = {"name": "heavy", "tip_force_N": [3.0, 0.0, 0.0]}  # ~2.4 × ε_max at the worst sample


def _robot_file(loads=None, requirements=None, base=SEC5):
    return with_load_blocks(template(base), loads, requirements)


@pytest.fixture(scope="module")
def sec5():
    return resolve_robot(parse_robot(template(SEC5)))


@pytest.fixture(scope="module")
def checked(tmp_path_factory):
    """``check --json`` of the robot with a light and a heavy case (one in-process run)."""
    f = tmp_path_factory.mktemp("rlchecks") / "r.json"
    f.write_text(json.dumps(_robot_file([LIGHT, HEAVY], {"min_tip_stiffness_N_mm": 1e-4})))
    import contextlib
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(["check", str(f), "--json"])
    return code, json.loads(out.getvalue())


def _ratios_by_hand(su, r):
    """Per segment, per notch: (bending strain + axial strain) / ε_max, written apart from
    checks.load_capacity: the outer tube carries τ − N, the inner τ (docs/loads.md)."""
    out = []
    for seg, st, ch, eps in zip(su.rr.segments, r.states, su.chains, r.strain):
        p, d = ch.pairs, seg.design
        j = ch.notch
        axial = max(float(np.max(np.abs(st.tau - st.N) / (p.E_o * p.area_o[j]))),
                    abs(st.tau) / float(np.min(p.E_i * p.area_i)))
        out.append((np.asarray(eps) + axial) / min(d.outer.material.strain_max, d.inner.material.strain_max))
    return out


def test_light_case_passes_and_heavy_fails_naming_sample_segment_notch(checked):
    code, rows = checked
    assert code == 1
    c80 = [r for r in rows if r["code"].startswith("C80")]
    light = {r["code"]: r for r in c80 if r["extra"].get("load_case") == "light"}
    heavy = {r["code"]: r for r in c80 if r["extra"].get("load_case") == "heavy"}
    assert set(light) == set(heavy) == {"C801", "C802", "C803", "C804"}
    # the light case fails nothing (the unloaded segment 1 passes ε_FS at one sample: warn at most)
    assert all(r["status"] != "fail" for r in light.values())
    assert light["C804"]["status"] == "pass"
    c = heavy["C801"]
    assert c["status"] == "fail" and c["value"] > 1
    line = check_line(c, c["segment"])
    seg, notch, sample = int(c["extra"]["segment"]), c["notch"], int(c["extra"]["sample"])  # extras are numbers
    assert line.startswith(f"FAIL C801 loads.strain segment {seg} notch {notch}: heavy:")
    assert f"sample {sample} of 16 (z0 = " in line
    assert any(r["code"] == "C805" and r["status"] == "pass" for r in c80)


def test_heavy_strain_is_a_direct_robot_response_at_the_named_joints(checked, sec5):
    _, rows = checked
    c = next(r for r in rows if r["code"] == "C801" and r["extra"]["load_case"] == "heavy")
    ex = c["extra"]
    z0, q, th = ex["z0_mm"], [ex["q1_mm"], ex["q2_mm"]], [ex["theta1_rad"], ex["theta2_rad"]]
    case = parse_robot(_robot_file([HEAVY])).extras["loads"][0]
    su = rl.setup(sec5, z0, q, th, k=single_loads.CHECK_K)
    mine = _ratios_by_hand(su, rresp.respond(su, case))
    # the same solve from the same joints (printed to full precision in the JSON): equal to rounding
    assert mine[int(ex["segment"]) - 1][c["notch"] - 1] == pytest.approx(c["value"], rel=1e-9)
    # and it is the worst over every sample, segment and notch
    samples = rlc.samples_of(sample_joints(sec5, 8192))
    best = max((float(v[n]), i + 1, k + 1, n + 1) for i, (z, qq, tt) in enumerate(samples)
               for su_ in [rl.setup(sec5, z, qq, tt, k=single_loads.CHECK_K)]
               for k, v in enumerate(_ratios_by_hand(su_, rresp.respond(su_, case))) for n in range(v.size))
    assert best[1:] == (int(ex["sample"]), int(ex["segment"]), c["notch"])


def test_one_segment_robot_file_is_the_single_pair_with_its_loads(capsys):
    flat = template("table1_nitinol")
    cases = [{"name": "push", "tip_force_N": [0.5, 0.0, 0.0]}, {"name": "big", "tip_force_N": [60.0, 0.0, 0.0]}]
    shared = {k: flat[k] for k in ("format", "name", "description", "section", "material", "fabrication",
                                   "strain_design") if k in flat}
    own = {k: v for k, v in flat.items() if k not in shared}
    robot = parse_robot({**shared, "segments": [own], "loads": cases})
    single = parse_design({**flat, "loads": cases})
    assert robot.m == 1 and robot.segments[0].design == single  # check and build then run its C801-C806
    # the robot path (robot_response) at the pair's joints agrees with the single pair's (response)
    res = resolve(single)
    want = single_loads.run(res, sweep(res), DEFAULT_SETTINGS)
    rr = resolve_robot(robot)
    qs = single_loads._qs(sweep(res))
    got = rlc.run(rr, [(0.0, np.array([q]), np.array([0.0])) for q in qs])
    assert [(c.code, c.status) for c in got] == [(c.code, c.status) for c in want]
    assert [c.status for c in want if c.code == "C801"] == ["warn", "fail"]  # two verdicts are tried
    for g, w in zip(got, want):
        # the same notch states by two models (robot_response of one segment, response of the pair):
        # they agree to the Newton tolerance, 1e-6 relative is far above it and far below any verdict margin
        if g.code in ("C802", "C803"):
            assert g.value == pytest.approx(w.value, rel=1e-6, abs=1e-9)
        if g.code == "C801" and g.status == "warn":  # the robot's value is the ratio to ε_FS, the pair's the strain
            assert g.value * single.strain_design == pytest.approx(w.value, rel=1e-6)


def _exit_2(tmp_path, capsys, data, field, text=None):
    f = tmp_path / "bad.json"
    f.write_text(text if text is not None else json.dumps(data))
    out = tmp_path / "out"
    assert main(["check", str(f)]) == 2
    assert field in capsys.readouterr().err
    assert main(["build", str(f), "-o", str(out), "--no-figures", "--quiet"]) == 2
    assert field in capsys.readouterr().err and not out.exists()


def test_nan_and_an_arc_beyond_the_robot_exit_2_writing_nothing(tmp_path, capsys):
    text = json.dumps(_robot_file([{"name": "a", "tip_force_N": [0.0, 0.0, 0.0]}])).replace(
        '"tip_force_N": [0.0', '"tip_force_N": [NaN')
    _exit_2(tmp_path, capsys, None, "loads[0].tip_force_N[0]", text)
    _exit_2(tmp_path, capsys, _robot_file([{"name": "a", "tip_force_N": [0.1, 0, 0], "at_mm": 500.0}]),
            "loads[0].at_mm")


def test_a_one_segment_robots_arc_is_held_to_its_pair(tmp_path, capsys):
    flat = template("table1_nitinol")
    shared = {k: flat[k] for k in ("format", "name", "description", "section", "material", "fabrication",
                                   "strain_design") if k in flat}
    own = {k: v for k, v in flat.items() if k not in shared}
    # Table I's pair is 64.71 mm long (its outer tube): 900 mm is beyond it
    _exit_2(tmp_path, capsys, {**shared, "segments": [own], "loads": [{"name": "a", "at_mm": 900.0}]},
            "loads[0].at_mm")


@pytest.mark.parametrize("loads, requirements, field", [
    ([{"name": "a", "tip_force_N": [0.1, 0, 0], "at_mm": -1}], None, "loads[0].at_mm"),
    ([{"name": "a"}, {"name": "a"}], None, "loads[1].name"),
    (None, {"min_tip_stiffness_N_mm": -0.5}, "requirements.min_tip_stiffness_N_mm"),
    (None, {"min_capacity_N": 1.0}, "requirements.min_capacity_N"),  # robots of 2+ segments: refused
])
def test_bad_blocks_are_refused_naming_the_field(loads, requirements, field):
    with pytest.raises(DesignError) as e:
        parse_robot(_robot_file(loads, requirements))
    assert field in e.value.format()


def test_gravity_needs_every_tubes_density():
    d = _robot_file([{"name": "g", "gravity_m_s2": [0, 0, -9.81]}])
    d["segments"][1]["material"] = "colorfabb_ht"  # a material without density_g_cm3
    with pytest.raises(DesignError) as e:
        parse_robot(d)
    msg = e.value.format()
    assert "loads[0].gravity_m_s2" in msg and "segment 2 outer" in msg and "density_g_cm3" in msg
    ok = parse_robot(_robot_file([{"name": "g", "gravity_m_s2": [0, 0, -9.81], "payload_g": 2}]))
    (case,) = ok.extras["loads"]
    assert case.points[0].force == pytest.approx((0.0, 0.0, -2e-3 * 9.81), abs=1e-15)  # 2 g × 9.81 m/s²


def test_a_robot_without_loads_gets_no_load_checks(sec5):
    assert rlc.run(sec5, rlc.samples_of(sample_joints(sec5, 8192))) == []


def test_the_robot_report_lists_the_load_checks(sec5):
    import jsonschema
    from referencing import Registry, Resource

    from cppr_fab.app.robot_build import _markdown, loads_report, robot_report
    from cppr_fab.model.workspace import workspace

    rr = dataclasses.replace(sec5, robot=parse_robot(_robot_file([HEAVY], {"min_tip_stiffness_N_mm": 1.0})))
    w = workspace(rr, samples=64)
    samples = rlc.samples_of(w.joints)[:2]
    found = rlc.run(rr, samples)
    rep = robot_report(rr, w.to_dict(), found)
    rep["loads"] = loads_report(rr, samples, found)
    rep["files"] = []
    root = ROOT / "cppr_fab" / "schema"
    schemas = [json.loads((root / n).read_text()) for n in ("report.schema.json", "robot_report.schema.json")]
    reg = Registry().with_resources([(s["$id"], Resource.from_contents(s)) for s in schemas])
    jsonschema.Draft202012Validator(schemas[1], registry=reg).validate(json.loads(json.dumps(rep)))
    assert [c["code"] for c in rep["loads"]["checks"]] == ["C801", "C802", "C803", "C804", "C805"]
    md = _markdown(rep, [{"checks": [], "notches": []}] * 2, figures=False)
    c801 = rep["loads"]["checks"][0]
    assert f"| FAIL | C801 | segment {int(c801['extra']['segment'])} notch {c801['notch']} | heavy:" in md
    assert f"- `FAIL C801 loads.strain segment {int(c801['extra']['segment'])} notch {c801['notch']}: heavy:" in md


def test_the_design_command_keeps_the_blocks(sec5):
    from cppr_fab.app.robot_file import robot_dict

    blocks = {"loads": [dict(LIGHT, at_mm=60.0)], "requirements": {"min_tip_stiffness_N_mm": 0.5}}
    rr = dataclasses.replace(sec5, robot=parse_robot(_robot_file(**blocks)))
    out = robot_dict(rr)
    assert {k: out[k] for k in blocks} == blocks
    assert parse_robot(out).extras["loads"] == rr.robot.extras["loads"]

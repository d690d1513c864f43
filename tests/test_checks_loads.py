"""Design-file ``loads``/``requirements`` and checks C801–C806 (checks/loads.py)."""

from __future__ import annotations

import pytest

from cppr_fab.app.design_file import design_dict, parse_design
from cppr_fab.checks import run_checks
from cppr_fab.model import loads as ld
from cppr_fab.model import response as rsp
from cppr_fab.model import statics as stx
from cppr_fab.model.design import resolve
from cppr_fab.model.errors import DesignError
from tests.helpers import template, with_load_blocks


def _with(data, loads=None, requirements=None):
    return with_load_blocks(data, loads, requirements)


@pytest.fixture(scope="module")
def t1():
    return template("table1_nitinol")


def test_load_cases_parse_payload_and_round_trip(t1):
    d = parse_design(_with(t1, [{"name": "tool", "tip_force_N": [0.1, 0, 0], "payload_g": 10,
                                 "gravity_m_s2": [0, 0, -9.81]}], {"min_tip_stiffness_N_mm": 0.01}))
    (case,) = d.extras["loads"]
    # the payload's weight m g (10 g × 9.81 m/s² = 0.0981 N) joins the tip force
    assert case.points[0].force == pytest.approx((0.1, 0.0, -0.0981), abs=1e-15)
    assert case.gravity == (0.0, 0.0, -9.81)
    out = design_dict(d)
    assert out["loads"][0]["payload_g"] == 10 and out["requirements"] == {"min_tip_stiffness_N_mm": 0.01}
    assert parse_design(out).extras["loads"] == d.extras["loads"]


@pytest.mark.parametrize("loads, requirements, field", [
    ([{"name": "a", "tip_force_N": [1, 0]}], None, "loads[0].tip_force_N"),
    ([{"name": "a", "tip_force_N": [1e9, 0, 0]}], None, "loads[0].tip_force_N"),
    ([{"name": "a", "payload_g": 5}], None, "loads[0].payload_g"),
    ([{"name": "a"}, {"name": "a"}], None, "loads[1].name"),
    ([{"name": "a", "gravity_m_s2": [0, 0, "x"]}], None, "loads[0].gravity_m_s2"),
    (None, {"min_capacity_N": -1}, "requirements.min_capacity_N"),
    (None, {"min_tip_stiffness_N_mm": -0.5}, "requirements.min_tip_stiffness_N_mm"),
])
def test_bad_loads_are_refused_naming_the_field(t1, loads, requirements, field):
    with pytest.raises(DesignError) as e:
        parse_design(_with(t1, loads, requirements))
    assert field in e.value.format()


def test_gravity_without_density_is_refused():
    data = _with(template("design1_square_base_first"), [{"name": "g", "gravity_m_s2": [0, 0, -9.81]}])
    with pytest.raises(DesignError) as e:
        parse_design(data)
    assert "density_g_cm3" in e.value.format() and "loads[0].gravity_m_s2" in e.value.format()


def test_checks_judge_each_case_over_the_range(t1):
    loads = [{"name": "light", "tip_force_N": [0.05, 0, 0]}, {"name": "heavy", "tip_force_N": [6, 0, 0]}]
    r = resolve(parse_design(_with(t1, loads, {"min_tip_stiffness_N_mm": 1.0, "min_capacity_N": 0.01})))
    checks = [c for c in run_checks(r) if c.code.startswith("C8")]
    by = {(c.code, dict(c.extra).get("load_case")): c for c in checks}
    assert by[("C801", "light")].status == "pass"
    assert by[("C801", "heavy")].status == "fail"  # 6 N at the tip passes ε_max = 6 %
    # C801's value is the worst peak strain of the cases' solves: recompute one end independently
    ch = stx.chain(r.design, 2.95)
    peak = rsp.respond(r.design, ch, ld.LoadCase(points=(ld.PointLoad(force=(0.05, 0, 0)),))).strain.max()
    assert by[("C801", "light")].value >= peak
    # Table I's tip is far softer than 1 N/mm, and a 0.01 N capacity is met
    assert by[("C805", None)].status == "fail" and by[("C805", None)].value < 1.0
    assert by[("C806", None)].status == "pass"
    codes = [c.code for c in checks]
    assert codes == sorted(codes)


def test_no_loads_no_c8xx(t1):
    assert not [c for c in run_checks(resolve(parse_design(t1))) if c.code.startswith("C8")]

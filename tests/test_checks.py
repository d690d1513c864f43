"""Design checks as a whole: the rule table, results as data, the exit status, the actuation range
and sweep every rule reads, and the paper's Table I prototype across the rules.

The rules themselves are tested per group: test_checks_clearance (1xx), _buckling (2xx), _strain
(3xx), _closure (4xx), _validity (5xx), _fabrication (6xx). Variants are built the way users write
designs (check_cases.py).
"""

from __future__ import annotations

import dataclasses
import re
import subprocess
import sys

import numpy as np
import pytest

from cppr_fab import checks
from cppr_fab.app.design_file import parse_design
from cppr_fab.checks import RULES, Check, actuation_range, exit_status, run_checks
from cppr_fab.model import mechanics as mech
from cppr_fab.model.design import resolve
from check_cases import TABLE1, pick, run, statuses, variant


# --------------------------------------------------------------------------- structure


def test_rules_have_stable_unique_codes_and_names():
    assert len({name for name, _ in RULES.values()}) == len(RULES)
    for code, (name, rule) in RULES.items():
        assert re.fullmatch(r"C[1-8]\d\d", code)  # 7xx: across the segments of a robot; 8xx: loads
        assert re.fullmatch(r"[a-z_]+(\.[a-z_]+)*", name)
        assert rule


def test_results_are_data_in_code_order(table1_checks):
    for c in table1_checks:
        assert RULES[c.code][0] == c.name
        assert c.status in ("pass", "warn", "fail")
        assert c.notch is None or 1 <= c.notch <= 10
        assert "\n" not in c.message
        d = c.to_dict()
        assert set(d) == {"code", "name", "status", "notch", "value", "limit", "message", "extra"}
    keys = [(c.code, c.notch or 0) for c in table1_checks]
    assert keys == sorted(keys)
    assert len(set(keys)) == len(keys)  # one result per rule and notch
    assert run(TABLE1) == table1_checks  # deterministic (and pure: same input, same output)
    with pytest.raises(dataclasses.FrozenInstanceError):
        table1_checks[0].status = "fail"  # type: ignore[misc]


def test_exit_status():
    ok = Check("C101", "clearance.fit", "pass", None, 1.0, 0.0, "fine")
    warn = dataclasses.replace(ok, status="warn")
    fail = dataclasses.replace(ok, status="fail")
    assert exit_status([]) == 0
    assert exit_status([ok, warn]) == 0
    assert exit_status([ok, warn, fail]) == 1


def test_checks_do_not_import_matplotlib():
    code = "import sys, cppr_fab.checks; assert 'matplotlib' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


# --------------------------------------------------------------------------- the Table I prototype


def test_table1_passes_buckling_and_strain_over_pm4(table1_checks):
    assert actuation_range(resolve(parse_design(TABLE1))) == (-4.0, 4.0)
    for code in ("C201", "C202", "C203", "C204", "C301"):
        assert statuses(table1_checks, code) == {"pass"}, code
    assert len(pick(table1_checks, "C301")) == 10
    assert exit_status(table1_checks) == 0  # its only findings are warnings (c > h: β ≈ 0.6)
    # the strain limit is reached at about q = +4 mm (paper Sec. IV-A): notch 10 is within 1 % of it
    c10 = pick(table1_checks, "C301", 10)[0]
    assert c10.value == pytest.approx(0.02, rel=0.01)
    assert dict(c10.extra)["q_mm"] == pytest.approx(4.0)


def test_actuation_range_defaults_to_design_point_and_push_strain_limit():
    data = variant(TABLE1, lambda d: d.pop("actuation"))
    r = resolve(parse_design(data))
    q_min, q_max = actuation_range(r)
    assert q_max == r.q
    assert q_min < 0
    p = mech.notch_pairs(r.design)
    peak = mech.peak_strain(p, mech.solve_q(p, [q_min]))[0]
    assert peak == pytest.approx(r.design.strain_design, rel=1e-9)
    assert statuses(run_checks(r), "C301") == {"pass"}  # the default range ends at ε_FS


def test_sweep_covers_the_range_with_its_ends_and_zero():
    r = resolve(parse_design(TABLE1))
    sw = checks.sweep(r, samples=11)
    assert sw.q[0] == -4.0 and sw.q[-1] == 4.0 and 0.0 in sw.q
    assert np.all(np.diff(sw.q) > 0)
    assert np.all(sw.state.kappa[sw.q < 0, 0] == 0)  # first-notch rule

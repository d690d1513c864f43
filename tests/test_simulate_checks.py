"""``simulate --q`` against the checks (#18 item 8): q beyond the checked actuation range is
flagged, and a flat-cut table cut by a rotary laser reports the made part's (radial walls) strain,
which ``strain_ok`` judges. Compared with check C609's own numbers and the build's flat-to-radial
comparison (cut_conversion), not with the simulate code's output."""

from __future__ import annotations

import json

import pytest

from cppr_fab.app.cli import _load, main
from cppr_fab.checks import run_checks
from cppr_fab.model.cut_conversion import flat_to_radial
from cppr_fab.model.design import resolve

from helpers import ROOT

TABLE1 = ROOT / "templates" / "table1_nitinol.json"


def _simulate(capsys, path, qs) -> dict:
    assert main(["simulate", str(path), "--q=" + ",".join(f"{q:.12g}" for q in qs), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.fixture(scope="module")
def table1():
    resolved = resolve(_load(TABLE1))
    c609 = next(c for c in run_checks(resolved) if c.code == "C609")
    return resolved, c609


def test_laser_cut_strain_is_c609s(table1, capsys):
    resolved, c609 = table1
    x = dict(c609.extra)
    pull, push = x["q_pull_radial_mm"], x["q_push_radial_mm"]
    out = _simulate(capsys, TABLE1, [x["q_mm"], pull, push, 4.0])
    assert out["q_range_mm"] == [-3.25, 2.95]  # the design file's actuation range, which C609 sweeps
    at_peak, at_pull, at_push, at_4 = out["results"]
    # C609's peak over the range is the laser-cut strain at its q (same solve: 1e-12 is round-off)
    assert at_peak["peak_strain_laser_cut"] == pytest.approx(c609.value, rel=1e-12)
    # where C609 says the radial pair reaches ε_FS, it does (q_at_strain inverts the tension: 1e-9)
    for r in (at_pull, at_push):
        assert r["peak_strain_laser_cut"] == pytest.approx(resolved.design.strain_design, rel=1e-9)
        assert r["strain_ok"]
    # the case: the flat model's 2.004 % is within ε_FS's 1 % tolerance, the laser-cut part's 2.9 % is not
    assert at_4["peak_strain"] == pytest.approx(0.02004, abs=5e-6)  # the "2.004 %"
    assert at_4["peak_strain_laser_cut"] == pytest.approx(0.029, abs=5e-4)  # "2.9 %", to the two digits
    assert not at_4["strain_ok"] and not at_4["in_range"]
    assert "C609" in out["strain_reading"]


def test_laser_cut_strain_matches_the_flat_to_radial_comparison(table1, capsys):
    """An independent reading: cut_conversion's peak of the radial pair at the flat q_design."""
    resolved, _ = table1
    conv = flat_to_radial(resolved)
    (r,) = _simulate(capsys, TABLE1, [resolved.q])["results"]
    assert r["peak_strain_laser_cut"] == pytest.approx(conv["peak_strain_radial_at_q_design"], rel=1e-9)
    assert r["peak_strain"] == pytest.approx(conv["peak_strain_flat_at_q_design"], rel=1e-9)


def test_the_range_is_flagged_in_text_and_json(capsys):
    out = _simulate(capsys, TABLE1, [-3.25, -3.2505, -3.252, 2.95, 2.951, 4.0])
    # inside within 1 µm of an end (the tolerance), outside beyond it
    assert [r["in_range"] for r in out["results"]] == [True, True, False, True, True, False]
    assert main(["simulate", str(TABLE1), "--q=0,4"]) == 0
    frame, *text = capsys.readouterr().out.splitlines()
    assert frame.startswith("positions in the robot base frame")
    assert "strain %" in text[0] and "laser-cut %" in text[0]
    row0, row4 = text[1], text[2]
    assert "outside" not in row0 and row4.endswith("> eps_FS  outside the checked q range")
    assert "2.004" in row4 and "2.915" in row4  # per cent, as the reports give strain
    assert any("outside the checked actuation range -3.25 … 2.95 mm" in ln for ln in text)


def test_a_printed_design_has_one_reading(capsys):
    path = ROOT / "templates" / "design1_square_base_first.json"
    out = _simulate(capsys, path, [0.0, 1.0])
    assert all(r["peak_strain_laser_cut"] is None for r in out["results"])
    assert all(r["strain_ok"] == (r["peak_strain"] <= out["strain_design"] * 1.01) for r in out["results"])

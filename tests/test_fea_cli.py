"""`cppr-fab fea`, the design check and the Fig. 5 study (issue 13).

The FEA runs here are the cheapest that still exercise each path: one Table I notch on the
default mesh, one Fig. 5 point at both meshes. The full study (35 cells at two refinements) is in bench/bench_fea.py
and in ``test_full_fig5_study_trends``, which runs only with CPPR_FEA_STUDY=1: its minutes of CPU
are beyond CI's budget (docs/fea-study.md records its last run).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import sys
from pathlib import Path

import numpy as np
import pytest

from cppr_fab.app.cli import main
from helpers import needs_fea

ROOT = Path(__file__).resolve().parents[1]
TABLE1 = ROOT / "templates" / "table1_nitinol.json"



def test_without_the_extra_the_command_says_what_to_install(monkeypatch, capsys, tmp_path):
    monkeypatch.setitem(sys.modules, "skfem", None)  # import skfem → ImportError
    assert main(["fea", str(TABLE1), "-o", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "pip install -e '.[fea]'" in err
    assert not (tmp_path / "o").exists()


@needs_fea
@pytest.mark.parametrize("arg", ["--notches=0", "--notches=11", "--notches=a,b"])
def test_bad_notch_list_is_refused(arg, capsys):
    assert main(["fea", str(TABLE1), arg]) == 2
    assert "--notches" in capsys.readouterr().err


@needs_fea
def test_study_refuses_a_design(capsys):
    assert main(["fea", str(TABLE1), "--study", "fig5"]) == 2


def test_substituting_the_model_values_leaves_the_tip():
    """substituted_pairs with the model's own γ̄ and EI is the identity (an independent path: the
    tip comes from mechanics.shape both ways)."""
    from cppr_fab.app.design_file import load_design
    from cppr_fab.fea.design_check import _tip, substituted_pairs
    from cppr_fab.model import mechanics as mech
    from cppr_fab.model.design import resolve

    r = resolve(load_design(TABLE1))
    p = mech.notch_pairs(r.design)
    j = np.array([0, 4, 9])
    same = substituted_pairs(p, j, p.gbar_o[j], p.gbar_i[j], p.EI_o[j], p.EI_i[j])
    np.testing.assert_allclose(_tip(same, r.q, r.design.tip_length), _tip(p, r.q, r.design.tip_length), atol=1e-12)
    # a softer outer notch with a smaller offset moves the tip
    soft = substituted_pairs(p, j, 0.9 * p.gbar_o[j], p.gbar_i[j], 0.7 * p.EI_o[j], p.EI_i[j])
    assert np.hypot(*(_tip(soft, r.q, r.design.tip_length) - _tip(p, r.q, r.design.tip_length))[:2]) > 1e-3


def test_trends_hold_reads_the_rows():
    from cppr_fab.fea.study import FIG5_CONFIGS, trends_hold

    def rows(f):
        return [{"h_star": h, "c_star": c, "g_star": g, "gap": f(k, g)}
                for k, (h, c) in enumerate(FIG5_CONFIGS) for g in (0.3, 0.6, 0.9)]

    good = trends_hold(rows(lambda k, g: (k + 1) * (1.0 - g)))
    assert good == {"gap_shrinks_with_longer_notches": True, "gap_shrinks_with_depth": True}
    bad = trends_hold(rows(lambda k, g: (5 - k) * (1.0 - g)))
    assert bad["gap_shrinks_with_longer_notches"] is False


def test_fig5_figure_is_a_png():
    from cppr_fab.report.fea_figures import fig5_png

    rows = [{"h_star": h, "c_star": c, "g_star": g, "gamma_star_model": 0.3 + g / 3, "gamma_star_fea": 0.28 + g / 3}
            for h, c in ((1.75, 0.25), (0.25, 1.75)) for g in (0.3, 0.6, 0.9)]
    png = fig5_png(rows)
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert fig5_png(rows) == png  # deterministic


@needs_fea
def test_table1_notch_check_writes_json(tmp_path, capsys):
    """The benchmark-free path: notch 10 of Table I on the default mesh (~25 s of CPU)."""
    out = tmp_path / "fea"
    assert main(["fea", str(TABLE1), "--notches", "10", "--no-fine", "--json", "-o", str(out)]) == 0
    res = json.loads(capsys.readouterr().out)
    assert json.loads((out / "table1_nitinol.fea.json").read_text()) == res
    (row,) = res["notches"]
    assert row["notch"] == 10
    for tube in ("outer", "inner"):
        t = row[tube]
        # the Table I notches are long against c (h ≈ c): the FEA offset is within a few % of γ̄,
        # below it (the rigid parts bend a little), and the cell is softer than E·I over h
        assert 0.9 < t["gamma_ratio"] < 1.0
        assert 0.5 < t["EI_ratio"] < 1.0
        assert t["gamma_off"] == (abs(t["gamma_ratio"] - 1) > 0.05)
    assert math.isfinite(res["tip_shift_mm"]) and res["tip_shift_mm"] > 0
    (c508,) = res["checks"]
    assert c508["code"] == "C508" and c508["notch"] == 10
    worst = max(abs(row[t]["gamma_ratio"] - 1) for t in ("outer", "inner"))
    assert c508["value"] == pytest.approx(worst, rel=1e-9)
    assert c508["status"] == ("warn" if worst > 0.05 else "pass")
    md = (out / "table1_nitinol.fea.md").read_text()
    assert "| 10 | outer |" in md and "C508" in md and "tip moves" in md


def test_c508_warns_past_five_percent():
    from cppr_fab.checks.validity import fea_neutral_axis

    def row(j, ratio):
        d = {"gamma_model": 1.0, "gamma_ends": ratio}
        return {"notch": j, "outer": {"default": d}, "inner": {"default": {"gamma_model": 2.0, "gamma_ends": 2.0}}}

    out = fea_neutral_axis([row(1, 0.96), row(2, 0.94), row(3, 1.06)])
    assert [c.status for c in out] == ["pass", "warn", "warn"]
    assert [c.notch for c in out] == [1, 2, 3]
    assert out[1].value == pytest.approx(0.06) and out[1].limit == 0.05


@needs_fea
def test_one_fig5_point_sits_just_below_the_model():
    """h* = 1.75, c* = 0.25, g* = 0.6 on OD 3 / wall 0.1 at both refinements (~7 s of CPU): the
    study's own tube converged to the issue's 1 % (the whole study: test_full_fig5_study_trends)."""
    from cppr_fab.fea.study import study_point

    r = study_point(1.75, 0.25, 0.6, fine=True)
    assert r["gamma_star_fea"] < r["gamma_star_model"]
    # the paper's Fig. 5: at c* = 0.25 model and FEA nearly agree
    assert r["gap"] < 0.02 * r["gamma_star_model"]
    assert r["gamma_relative_difference"] < 0.01
    assert r["dofs_fine"] > 1.2 * r["dofs"]
    # the mesh error is small against the gap the study's trends compare
    assert abs(r["gamma_star_fea"] - r["gamma_star_fea_fine"]) < 0.2 * r["gap"]


@pytest.mark.skipif(os.environ.get("CPPR_FEA_STUDY") != "1", reason="the full study takes minutes of CPU; "
                    "set CPPR_FEA_STUDY=1 (CI skips it for its time budget; docs/fea-study.md has its last run)")
def test_full_fig5_study_trends():
    """The whole Fig. 5 study at both refinements: every point converged (γ of the default mesh
    within 1 % of the fine one, the issue's criterion) and the paper's two trends hold."""
    from cppr_fab.fea.study import FIG5_CONFIGS, FIG5_G, fig5_study, trends_hold

    rows = fig5_study(fine=True)
    assert len(rows) == len(FIG5_CONFIGS) * len(FIG5_G)
    worst = max(rows, key=lambda r: r["gamma_relative_difference"])
    assert worst["gamma_relative_difference"] < 0.01, worst
    # the mesh error must also be small against the gaps the trends compare
    assert all(abs(r["gamma_star_fea"] - r["gamma_star_fea_fine"]) < 0.2 * r["gap"] for r in rows)
    assert trends_hold(rows) == {"gap_shrinks_with_longer_notches": True, "gap_shrinks_with_depth": True}


def test_c508_and_the_report_section_leave_an_uncut_inner_tube_out():
    """g_inner = 0: the inner cell is a plain tube, γ̄ = 0 (and γ_FEA = 0 by symmetry), so there is no
    relative deviation; C508 judges the outer tube alone and the section shows no ratio."""
    from cppr_fab.checks.validity import fea_neutral_axis
    from cppr_fab.report.fea_figures import fea_section

    cell = {"gamma_model": 1.0, "gamma_ends": 0.9, "gamma_mid": 0.98, "EI_model": 10.0, "EI": 8.0,
            "strain_backbone_model": 1.0, "strain_backbone": 0.8, "strain_cut_model": 1.0, "strain_cut": 0.8}
    uncut = {**cell, "gamma_model": 0.0, "gamma_ends": 0.0, "gamma_mid": 0.0}
    diffs = {"gamma_ends": 1e-4, "EI": 1e-3}
    row = {"notch": 3, "outer": {"default": cell, "relative_difference": diffs, "gamma_ratio": 0.9, "EI_ratio": 0.8},
           "inner": {"default": uncut, "relative_difference": diffs, "gamma_ratio": None, "EI_ratio": 0.8}}
    (c,) = fea_neutral_axis([row])
    assert c.status == "warn" and c.value == pytest.approx(0.1) and "inner" not in c.message
    res = {"notches": [row], "q_mm": 1.0, "tip_model": {"x_mm": 0.0, "z_mm": 1.0, "theta_rad": 0.0},
           "tip_fea": {"x_mm": 0.1, "z_mm": 1.0, "theta_rad": 0.0}, "tip_shift_mm": 0.1}
    md = "\n".join(fea_section(res, [c]))
    assert "| 3 | inner | 0.0000 | 0.0000 | — |" in md and "C508" in md


@needs_fea
def test_a_laser_cut_flat_table_is_solved_as_the_laser_cuts_it():
    """Table I is a flat-depth table cut on a rotary laser: the cells are the radial walls through
    each flat cut's arc, held to the beam model of that radial section (not the flat one)."""
    from cppr_fab.app.design_file import load_design
    from cppr_fab.fea.design_check import fabricated_geometry, notch_cells
    from cppr_fab.model import mechanics as mech
    from cppr_fab.model.design import resolve

    d = resolve(load_design(TABLE1)).design
    geom, says = fabricated_geometry(d)
    assert geom.cut == "radial" and "radial walls" in says
    outer, inner = notch_cells(geom, 9)
    assert outer.cut == inner.cut == "radial"
    # the arc the laser removes: the flat cut's chord ends on the outer circle (2 r1 acos((r1 - g)/r1))
    r1, g = d.outer.od / 2, d.notches.rows[9].g_outer
    assert outer.g == pytest.approx(2 * r1 * math.acos((r1 - g) / r1), rel=1e-12)
    flat, radial = mech.notch_pairs(d), mech.notch_pairs(geom)
    assert radial.gbar_o[9] < flat.gbar_o[9]  # radial walls keep more material: a smaller offset
    printed = dataclasses.replace(d, fabrication=dataclasses.replace(d.fabrication, method="print"))
    assert fabricated_geometry(printed)[0] is printed


# --------------------------------------------------------------------------- #18 items 10-11: the tip figures and the stiffness gap


def _table1_pairs():
    from cppr_fab.app.design_file import load_design
    from cppr_fab.fea.design_check import fabricated_geometry
    from cppr_fab.model import mechanics as mech
    from cppr_fab.model.design import resolve

    resolved = resolve(load_design(TABLE1))
    d, _ = fabricated_geometry(resolved.design)
    return resolved, d, mech.notch_pairs(d)


def _rows(p, notches, ratio_o, ratio_i, gamma_ratio=1.0):
    """Cell results as check_design gives them, of chosen ratios (no FEA): 0-based ``notches``."""
    rows = []
    for j in notches:
        r = {"notch": j + 1}
        for t, gbar, EI, ratio in (("outer", p.gbar_o, p.EI_o, ratio_o), ("inner", p.gbar_i, p.EI_i, ratio_i)):
            k = ratio(j) if callable(ratio) else ratio
            r[t] = {"default": {"gamma_ends": gamma_ratio * gbar[j], "EI": k * EI[j], "gamma_model": gbar[j],
                                "EI_model": EI[j], "gamma_mid": gbar[j]},
                    "EI_ratio": k, "gamma_ratio": gamma_ratio}
        rows.append(r)
    return rows


def test_ratio_over_cut_interpolates_between_solved_cuts():
    from cppr_fab.fea.design_check import ratio_over_cut

    got = ratio_over_cut([3.0, 1.0, 3.0], [0.7, 0.5, 0.9], [0.0, 1.0, 2.0, 3.0, 4.0])
    # equal cuts averaged (0.8 at g = 3), linear between, the nearest solved value beyond
    assert got == pytest.approx([0.5, 0.5, 0.65, 0.8, 0.8], abs=1e-15)


def test_a_common_stiffness_scale_moves_no_tip_and_scales_the_tension():
    """Eq 7 with every E·I of both tubes times s: the same curvature under s·τ, and eq 8 has no
    stiffness, so the shape at q is the model's and τ is s times the model's (closed form)."""
    from cppr_fab.fea.design_check import every_notch
    from cppr_fab.model import mechanics as mech

    resolved, d, p = _table1_pairs()
    q = resolved.q
    tau0 = float(mech.solve_q(p, [q]).tau[0])
    for solved in ([resolved.benchmark], list(range(d.notches.n))):  # one notch carried to all; all solved
        e = every_notch(d, p, _rows(p, solved, 0.7, 0.7), q)
        assert e["tip_shift_mm"] < 1e-9 and e["tip_shift_EI_only_mm"] < 1e-9  # the solve's tolerance
        assert e["tau_N"] == pytest.approx(0.7 * tau0, rel=1e-9)
        assert e["tubes_alike"] and e["tube_ratio_difference_max"] < 1e-12
        assert all(r["outer"]["EI_ratio"] == pytest.approx(0.7, rel=1e-12) for r in e["notches"])
    # the outer tube softer than the inner: no longer alike, the shape moves
    e = every_notch(d, p, _rows(p, [resolved.benchmark], 0.7, 0.9), q)
    assert not e["tubes_alike"] and e["tube_ratio_difference_max"] == pytest.approx(0.25, rel=1e-12)
    # (0.0125 mm on Table I: eq 7 couples the tubes only through κ_i = κ_o / (1 − d κ_o); far above 1e-9)
    assert e["tip_shift_mm"] > 1e-3


def test_with_every_notch_solved_the_two_tips_coincide():
    """check_design's solved-notches tip (the FEA values substituted directly) and the every-notch
    tip (through the interpolation) are one when nothing is left to interpolate."""
    from cppr_fab.fea.design_check import _tip, every_notch, substituted_pairs

    resolved, d, p = _table1_pairs()
    n = d.notches.n
    rows = _rows(p, range(n), lambda j: 0.55 + 0.02 * j, lambda j: 0.56 + 0.015 * j, gamma_ratio=0.98)
    idx = np.arange(n)
    sub = substituted_pairs(p, idx, [r["outer"]["default"]["gamma_ends"] for r in rows],
                            [r["inner"]["default"]["gamma_ends"] for r in rows],
                            [r["outer"]["default"]["EI"] for r in rows], [r["inner"]["default"]["EI"] for r in rows])
    direct = _tip(sub, resolved.q, d.tip_length)
    e = every_notch(d, p, rows, resolved.q)
    assert [e["tip"][k] for k in ("x_mm", "z_mm", "theta_rad")] == pytest.approx(list(direct), abs=1e-12)
    assert all(r["solved"] for r in e["notches"])


def test_the_tip_lines_name_the_notches_each_figure_uses():
    from cppr_fab.fea.design_check import every_notch
    from cppr_fab.report.fea_figures import fea_meaning_lines, fea_tip_lines, notch_list

    assert notch_list([10]) == "notch 10" and notch_list([1, 3, 5, 6, 7]) == "notches 1, 3, 5–7"
    assert notch_list([4, 5]) == "notches 4, 5" and notch_list(range(1, 11)) == "notches 1–10"
    resolved, d, p = _table1_pairs()
    tip = {"x_mm": 1.0, "z_mm": 2.0, "theta_rad": 0.0}
    for solved, want in (([9], ["notch 10 alone (the beam model's in notches 1–9)",
                                "notches 1–9 at the γ_FEA/γ̄ and (EI)_FEA/EI of notch 10, the same for all"]),
                         ([5, 9], ["notches 6, 10 alone (the beam model's in notches 1–5, 7–9)",
                                   "interpolated linearly over the cut size g"]),
                         (list(range(10)), ["notches 1–10 (every notch solved)", "every notch solved: the same values"])):
        rows = _rows(p, solved, 0.7, 0.7)
        res = {"q_mm": resolved.q, "notches": rows, "tip_model": tip, "tip_fea": tip, "tip_shift_mm": 0.5,
               "tip_fea_notches": [j + 1 for j in solved], "every_notch": every_notch(d, p, rows, resolved.q)}
        text = "\n".join(fea_tip_lines(res))
        assert all(w in text for w in want), text
        meaning = "\n".join(fea_meaning_lines(res))
        assert "30 % softer" in meaning and "scales alike" in meaning and "sections.py" in meaning
        assert f"{res['every_notch']['tau_N']:.4g} N (-30 %)" in meaning


@needs_fea
def test_fea_all_on_a_small_design_gives_one_tip_and_says_what_the_gap_means(tmp_path, capsys):
    """Two identical notches (one cell per tube, ~5 s): --all solves both; the solved-notches and the
    every-notch figures are the same number; --notches 1 names notch 2 as left at the beam model."""
    from helpers import uniform_design

    f = tmp_path / "two.json"
    f.write_text(json.dumps(uniform_design(2)))
    assert main(["fea", str(f), "--all", "--no-fine", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    e = res["every_notch"]
    assert res["tip_fea_notches"] == [1, 2] and all(r["solved"] for r in e["notches"])
    assert e["tip_shift_mm"] == pytest.approx(res["tip_shift_mm"], abs=1e-12)
    assert main(["fea", str(f), "--notches", "1", "--no-fine"]) == 0
    text = capsys.readouterr().out
    assert "in notch 1 alone (the beam model's in notch 2)" in text
    assert "notch 2 at the γ_FEA/γ̄ and (EI)_FEA/EI of notch 1" in text
    assert "Tension and force scale with the stiffness" in text and "sections.py" in text

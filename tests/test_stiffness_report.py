"""The build's stiffness summary (report.json ``stiffness``, report.md, fig_stiffness.png) against the
loads model's own independent pieces: the load capacity's bisection and the linear compliance."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cppr_fab.app.design_file import parse_design
from cppr_fab.checks import load_capacity as lc
from cppr_fab.checks.stiffness import stiffness_summary
from cppr_fab.model import compliance as cp
from cppr_fab.model import loads as ld
from cppr_fab.model import response as rsp
from cppr_fab.model import statics as stx
from cppr_fab.model.design import resolve
from helpers import ROOT, template


@pytest.fixture(scope="module")
def table1():
    return resolve(parse_design(template("table1_nitinol")))


@pytest.fixture(scope="module")
def summary(table1):
    return stiffness_summary(table1, curves=True)


def test_the_curves_are_the_loaded_solve_s(table1, summary):
    """Every point of the figure's curves (Broyden steps along the capacity's load paths) is the
    loaded solve's own (statics.solve, hybr from the unloaded state): deflection along the load to
    1e-6 mm and peak strain to 1e-9; the ε_FS load marked is the capacity's warning load."""
    d = table1.design
    ch = stx.chain(d, 0.0)
    caps = {c["direction"]: c for c in summary["at"][0]["capacity"]}
    for name, c in summary["deflection"]["axes"].items():
        u = np.asarray(c["direction"])
        assert c["strain_design_N"] == caps["+" + name]["warn_N"]
        for f, defl, eps in list(zip(c["load_N"], c["deflection_mm"], c["peak_strain"]))[1::2]:
            r = rsp.respond(d, ch, ld.LoadCase(points=(ld.PointLoad(force=tuple(f * u)),)))
            assert float(r.deflection @ u) == pytest.approx(defl, abs=1e-6), name
            assert lc.ratios(d, ch, r)["strain_design"] * d.strain_design == pytest.approx(eps, abs=1e-9), name
        # the curve brackets ε_FS: from below it to 1.25 × its load
        assert c["peak_strain"][0] < d.strain_design <= max(c["peak_strain"])


def test_the_curves_start_with_the_linear_compliance(table1, summary):
    """Each curve's first secant slope is the compliance along its axis, within the nonlinearity of
    one step (a sixth of the load to ε_FS: a few percent at most)."""
    d = table1.design
    C = cp.compliance(stx.solve(stx.chain(d, 0.0), ld.LoadCase()), d).C[:3, :3]
    for name, c in summary["deflection"]["axes"].items():
        u = np.asarray(c["direction"])
        slope = c["deflection_mm"][1] / c["load_N"][1]
        assert slope == pytest.approx(float(u @ C @ u), rel=0.05), name


def test_the_stiffness_command_prints_the_report_s_capacity(table1, summary, capsys):
    from cppr_fab.app.cli import main

    for at in summary["at"]:
        capsys.readouterr()
        design = str(ROOT / "templates" / "table1_nitinol.json")
        assert main(["stiffness", design, "--q", repr(at["q_mm"]), "--json"]) == 0
        got = json.loads(capsys.readouterr().out)["capacity"]
        assert got == at["capacity"]


def test_summary_at_zero_and_the_design_point(table1, summary):
    s = summary
    assert [a["q_mm"] for a in s["at"]] == [0.0, pytest.approx(table1.q)]
    for a in s["at"]:
        k = np.asarray(a["principal_stiffness_N_mm"])
        assert np.all(k > 0) and np.all(np.diff(k) >= 0), "softest first"
        D = np.asarray(a["principal_directions"])
        assert np.allclose(D @ D.T, np.eye(3), atol=1e-9), "orthonormal directions"
        C = np.asarray(a["compliance"])[:3, :3]
        for kv, v in zip(k, D):  # each direction is the compliance's own: C v = v / k
            assert np.allclose(0.5 * (C + C.T) @ v, v / kv, rtol=1e-6, atol=1e-12)
    assert [c["direction"] for c in s["at"][0]["capacity"]] == ["+x", "-x", "+y", "-y", "+z", "-z"]


def test_build_reports_stiffness_and_draws_its_figure(tmp_path):
    from cppr_fab.app.build import build

    r = build(parse_design(template("design2_circle_tip_first")), tmp_path, figures=True, step=False)
    rep = json.loads((r.folder / "report.json").read_text())
    assert len(rep["stiffness"]["at"]) == 2 and "deflection" in rep["stiffness"]
    assert "fig_stiffness.png" in r.files and (r.folder / "fig_stiffness.png").stat().st_size > 0
    md = (r.folder / "report.md").read_text()
    assert "## Stiffness" in md and "](fig_stiffness.png)" in md
    r2 = build(parse_design(template("design2_circle_tip_first")), tmp_path / "b", figures=False, step=False)
    rep2 = json.loads((r2.folder / "report.json").read_text())
    assert rep2["stiffness"]["at"] == rep["stiffness"]["at"], "the numbers do not depend on --no-figures"
    assert "deflection" not in rep2["stiffness"] and "fig_stiffness.png" not in r2.files


def test_robot_report_stiffness_over_the_workspace_matches_the_stiffness_command(tmp_path, capsys):
    """The robot build's stiffness samples are the ``stiffness --joints`` answers at the same joint
    sets (the two user paths to one number), and the softest is the least of them."""
    from cppr_fab.app.cli import main
    from helpers import ROOT

    design = str(ROOT / "templates" / "sec5_two_segment_nitinol.json")
    assert main(["build", "--no-step", design, "-o", str(tmp_path), "-q", "--no-figures"]) == 0
    rep = json.loads((tmp_path / "sec5_two_segment_nitinol" / "report.json").read_text())["stiffness"]
    samples = rep["samples"][:3]
    joints = [{"z0_mm": s["z0_mm"], "segments": [{"q_mm": q, "theta_deg": float(np.degrees(t))}
                                                for q, t in zip(s["q_mm"], s["theta_rad"])]} for s in samples]
    (tmp_path / "j.json").write_text(json.dumps(joints))
    capsys.readouterr()
    assert main(["stiffness", design, "--joints", str(tmp_path / "j.json"), "--json", "--no-capacity"]) == 0
    got = json.loads(capsys.readouterr().out)["results"]
    for s, g in zip(samples, got):
        assert g["principal_stiffness_N_mm"] == pytest.approx(s["principal_stiffness_N_mm"], rel=1e-9)
    soft = [s["principal_stiffness_N_mm"][0] for s in rep["samples"]]
    assert rep["softest_N_mm"]["min"] == min(soft) and rep["softest_at"]["principal_stiffness_N_mm"][0] == min(soft)

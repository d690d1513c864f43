"""Torsion of the Sec. V transmission pattern by FEA (fea/torsion_cell.py) against the robot model's
closed form (model/transmission_torsion.py via robot_statics.tube_pattern_GJ), and the FEA itself against the exact
torsion of a tube (docs/loads.md, "Torsion of the transmission").

The default tests: the uncut-tube verification on a coarse mesh and the pattern on the quick mesh
(40–48 k unknowns, 3–5 s of CPU each); the coarse/fine mesh study of docs/loads.md is opt-in
(CPPR_FEA_STUDY=1: minutes).
"""

from __future__ import annotations

import os

import pytest

try:
    import cholespy  # noqa: F401
    import skfem  # noqa: F401
except ImportError:  # pragma: no cover - depends on the install
    if os.environ.get("CI") == "true":
        raise
    pytest.skip("the fea extra is not installed (pip install -e '.[fea]')", allow_module_level=True)

from cppr_fab.fea.torsion_cell import transmission_torsion
from tests.helpers import ROOT

pytestmark = pytest.mark.fea


@pytest.fixture(scope="module")
def pattern():
    from cppr_fab.app.robot_file import load_robot
    from cppr_fab.model.robot import resolve_robot

    seg = resolve_robot(load_robot(ROOT / "templates" / "sec5_two_segment_nitinol.json")).segments[1]
    return seg.design, seg.pattern


def test_an_uncut_tube_twists_as_its_polar_moment(pattern):
    """No cuts: the clamped-and-turned run's interior twist rate gives G J of the stock tube. Its field
    u = θ(z) ẑ × r is quadratic, which P2 elements hold exactly on any mesh, so a coarse one (outlines
    at chord 0.05 mm, 0.6 mm around) will do; against the polar moment of those very polygons,
    ∫ r² dA by Green's theorem, J may only fall short (Saint-Venant's J ≤ I_p, equal for a circle
    alone): measured 0.990 of it (0.994 at chord 0.03). The notch cells' chord (t/30) gave −0.61 %
    against the circle too."""
    from cppr_fab.fea.torsion_cell import _twist, transmission_mesh
    from cppr_fab.model.outline import inner_polygon, outer_polygon
    from cppr_fab.model.section_polygons import polygon_properties

    d, p = pattern
    tube, chord = d.outer, 0.05
    tm = transmission_mesh(tube, "radial", 0.0, 0.2, 0.2, p.step, 4, circ_mm=0.6, dz_max=0.4, dz_min=0.1,
                           n_wall=2, chord_mm=chord)
    T, dphi, _ = _twist(tm, tube.E, 0.33)
    o, i = (polygon_properties([f(tube.section, chord)]) for f in (outer_polygon, inner_polygon))
    Ip = o["I_x"] + o["I_y"] - i["I_x"] - i["I_y"]
    ratio = T * (tm.z_b - tm.z_a) / dphi / (tube.E / (2 * 1.33) * Ip)
    assert 0.985 < ratio <= 1.0 + 1e-9, ratio


@pytest.mark.parametrize("tube_name, gap, lo, hi", [("outer", 0.2, 0.95, 1.17), ("inner", 0.2, 0.80, 1.00)])
def test_the_transmission_closed_form_matches_the_fea(pattern, tube_name, gap, lo, hi):
    """The Sec. V pattern (outer OD 3.0 wall 0.1, inner OD 2.088 wall 0.122, radial cuts of
    half-angle ~85°, h 0.8, cut axes turning 90° cell to cell) on the quick mesh, against the robot
    model's closed form (model/transmission_torsion.py: bridges with elastic roots in series with the
    rings' in-plane bending). docs/loads.md's table (quick mesh): FEA / closed 1.061 (outer, 0.2 mm
    rings), 0.899 (inner, 0.2) (the 1 and 3 mm rings there, 1.01–1.13, take 15–90 s each: not run by
    default); the coarse/fine meshes move the FEA by −3 to −4 %
    (the doc's study), so each band is the quick ratio −0.1/+0.1 wide: the model may not drift, and
    the old rigid-ring form (FEA / closed 0.066, 0.296) fails both. The bridges'
    Saint-Venant twist alone is far below: the couple they carry is real."""
    d, p = pattern
    tube, g = (d.outer, p.g_outer) if tube_name == "outer" else (d.inner, p.g_inner)
    r = transmission_torsion(tube, p.cut, g, p.h, gap, p.step, cells=4, mesh="quick")
    assert lo < r.ratio < hi, r
    assert r.fea > 5 * r.saint_venant


@pytest.mark.skipif(os.environ.get("CPPR_FEA_STUDY") != "1", reason="the torsion mesh study takes minutes of CPU; "
                    "CPPR_FEA_STUDY=1 runs it")
def test_torsion_study_converges(pattern):
    """Coarse against fine mesh within 3 % for both tubes, and the FEA / closed ratio the docs state
    (fine mesh: 51.3 and 48.2 N·mm² against the closed form's 50.6 and 55.8)."""
    d, p = pattern
    for tube, g, ratio in ((d.outer, p.g_outer, 1.01), (d.inner, p.g_inner, 0.86)):
        coarse = transmission_torsion(tube, p.cut, g, p.h, p.gap, p.step, mesh="coarse")
        fine = transmission_torsion(tube, p.cut, g, p.h, p.gap, p.step, mesh="fine")
        assert coarse.fea == pytest.approx(fine.fea, rel=0.03)
        assert fine.ratio == pytest.approx(ratio, abs=0.01)

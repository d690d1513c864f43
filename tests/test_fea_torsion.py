"""Torsion of the Sec. V transmission pattern by FEA (fea/torsion_cell.py) against the robot model's
closed form (model/robot_statics.cell_torsional_stiffness), and the FEA itself against the exact
torsion of a tube (docs/loads.md, "Torsion of the transmission").

The default tests: the uncut-tube verification on a coarse mesh and the pattern on the quick mesh
(~40 k unknowns, ~2 s of CPU); the coarse/fine mesh study of docs/loads.md is opt-in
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


def test_the_transmission_is_far_softer_in_torsion_than_the_closed_form(pattern):
    """The Sec. V pattern's inner tube (OD 2.088, wall 0.122, two radial cuts of half-angle 85°, h 0.8,
    gap 0.2, cut axes turning 90° cell to cell). The closed form takes the 0.2 mm rings between cells as
    rigid; in the FEA they bend in their plane between bridges 90° apart, and the transmission carries
    about 0.29 of the closed form's GJ (quick mesh 0.296, coarse 0.292, fine 0.285; the outer tube 0.066,
    0.063, 0.063): the closed form is 3.5× too stiff here, 16× for the outer tube. Still well above the
    bridges' Saint-Venant twist alone (6.9 N·mm²): the couple the bridges carry is real."""
    d, p = pattern
    r = transmission_torsion(d.inner, p.cut, p.g_inner, p.h, p.gap, p.step, cells=4, mesh="quick")
    assert r.closed == pytest.approx(169.4, rel=1e-3)  # the model's number today (docs/loads.md)
    assert 0.25 < r.ratio < 0.34, r
    assert r.fea > 5 * r.saint_venant


@pytest.mark.skipif(os.environ.get("CPPR_FEA_STUDY") != "1", reason="the torsion mesh study takes minutes of CPU; "
                    "CPPR_FEA_STUDY=1 runs it")
def test_torsion_study_converges(pattern):
    """Coarse against fine mesh within 3 % for both tubes, and the ratio the docs state."""
    d, p = pattern
    for tube, g, ratio in ((d.outer, p.g_outer, 0.063), (d.inner, p.g_inner, 0.285)):
        coarse = transmission_torsion(tube, p.cut, g, p.h, p.gap, p.step, mesh="coarse")
        fine = transmission_torsion(tube, p.cut, g, p.h, p.gap, p.step, mesh="fine")
        assert coarse.fea == pytest.approx(fine.fea, rel=0.03)
        assert fine.ratio == pytest.approx(ratio, abs=0.005)

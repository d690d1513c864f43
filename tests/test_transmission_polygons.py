"""Square and hexagonal transmission pairs (cppr_fab.model.transmission_polygons) against independent
integrations of the kept region, and the transmission model's limits for those sections."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cppr_fab.model import transmission as tx
from cppr_fab.model import transmission_polygons as tp
from cppr_fab.model.materials import builtin
from cppr_fab.model.sections import uncut_section
from cppr_fab.model.values import Tube, TubeSection

SQUARE = TubeSection("square", 7.0, 0.8)
HEXAGON = TubeSection("hexagon", 7.0, 0.8)  # od across corners: flats 7·√3/2 apart


def _half_planes(sec: TubeSection, inset: float) -> list[tuple[np.ndarray, float]]:
    """The outline as half-planes n·p ≤ o, built from the section's definition (flats normal to ±x;
    a hexagon's other flats at ±60°), not from outline.py's vertices; ``inset`` moves every flat in."""
    step = 90 if sec.shape == "square" else 60
    flat = (sec.od if sec.shape == "square" else sec.od * math.sqrt(3) / 2) / 2 - inset
    return [(np.array([math.cos(t), math.sin(t)]), flat) for t in np.deg2rad(np.arange(0, 360, step))]


def _strip(a: float, w: float) -> list[tuple[np.ndarray, float]]:
    u = np.array([math.cos(a), math.sin(a)])
    return [(u, w), (-u, w)]


def _vertices(planes) -> np.ndarray:
    """Vertices of the convex region ∩ {n·p ≤ o}: every pairwise line crossing inside all of them."""
    pts = []
    for i in range(len(planes)):
        for j in range(i + 1, len(planes)):
            (n1, o1), (n2, o2) = planes[i], planes[j]
            M = np.array([n1, n2])
            if abs(np.linalg.det(M)) < 1e-12:
                continue
            p = np.linalg.solve(M, [o1, o2])
            if all(n @ p <= o + 1e-9 for n, o in planes):
                pts.append(p)
    return np.array(pts)


def _row_integrals(planes, y: np.ndarray) -> np.ndarray:
    """∫ (1, x², y², xy) dx over the region's chord on each row y (exact: the chord from the half-planes)."""
    lo, hi = np.full_like(y, -np.inf), np.full_like(y, np.inf)
    for n, o in planes:
        rhs = o - n[1] * y
        if abs(n[0]) < 1e-12:
            hi = np.where(rhs < 0, -np.inf, hi)
        elif n[0] > 0:
            hi = np.minimum(hi, rhs / n[0])
        else:
            lo = np.maximum(lo, rhs / n[0])
    ok = hi > lo
    x0, x1 = np.where(ok, lo, 0.0), np.where(ok, hi, 0.0)
    return np.stack([x1 - x0, (x1**3 - x0**3) / 3, y * y * (x1 - x0), y * (x1**2 - x0**2) / 2])


def _gauss(planes) -> np.ndarray:
    """(A, ∫x², ∫y², ∫xy) of a convex region, exact to rounding: between consecutive vertex heights
    every row integral is a polynomial of degree ≤ 3 in y, which 2-point Gauss–Legendre integrates exactly."""
    v = _vertices(planes)
    if not len(v):
        return np.zeros(4)
    ys = np.unique(v[:, 1])
    t = np.array([-1.0, 1.0]) / math.sqrt(3)
    mid, half = (ys[1:] + ys[:-1]) / 2, (ys[1:] - ys[:-1]) / 2
    yq = (mid[:, None] + half[:, None] * t[None, :]).ravel()
    wq = np.repeat(half, 2)
    return (_row_integrals(planes, yq) * wq).sum(axis=1)


def _independent(sec: TubeSection, g: float, a: float) -> tuple[np.ndarray, np.ndarray]:
    """(A, ∫x², ∫y², ∫xy) in the design frame and the kept outer vertices, for the pair at angle a."""
    w = sec.half_extent - g
    outer = _half_planes(sec, 0.0) + _strip(a, w)
    bore = _half_planes(sec, sec.wall) + _strip(a, w)
    return _gauss(outer) - _gauss(bore), _vertices(outer)


CASES = [(sec, gs, a) for sec in (SQUARE, HEXAGON) for gs in (0.05, 0.3, 0.7, 1.0)
         for a in (0.0, math.pi / 2, math.pi / 4, 0.3, 2.0)]


@pytest.mark.parametrize("sec, g_share, a", CASES)
def test_the_pair_section_is_the_independently_integrated_kept_region(sec, g_share, a):
    """Area and second moments (design frame) to 1e-11 relative: the reference is exact (chords from
    the half-planes, Gauss–Legendre exact for the cubic row integrals), so only float64 rounding of
    a few hundred operations on numbers of size e⁴ remains (~1e-14). Extreme fibre over 36
    directions to 1e-12 mm (both are maxima over the same exact vertices, found independently)."""
    g = g_share * tp.g_max(sec)
    ps = tp.pair_section(sec, g, a)
    ref, verts = _independent(sec, g, a)
    J = ps.design_frame()
    scale = float(uncut_section(sec).I)
    assert ps.area == pytest.approx(ref[0], rel=1e-11)
    assert (J[0, 0], J[1, 1], J[0, 1]) == pytest.approx(tuple(ref[1:]), abs=1e-11 * scale)
    psi = np.linspace(0, np.pi, 36)
    n = np.stack([np.cos(psi + a), np.sin(psi + a)], axis=1)  # ψ from the cut axis, in the design frame
    assert ps.fibre(psi) == pytest.approx(np.abs(n @ verts.T).max(axis=1), abs=1e-12)
    assert ps.moment(psi) == pytest.approx(np.einsum("ki,ij,kj->k", n, J, n), abs=1e-11 * scale)


@pytest.mark.parametrize("sec, a", [(SQUARE, 0.0), (HEXAGON, math.pi / 2), (HEXAGON, 0.3)])
def test_a_raster_of_the_kept_region_agrees_within_its_grid_bound(sec, a):
    """A point-in-region raster (cell centres of a 1201² grid, spacing h) counts every cell whose centre
    is kept; only cells within h/√2 of the boundary can be misclassified, so |ΔA| ≤ √2 h P with P
    the kept region's boundary length (≤ outer + bore perimeter + 4 strip edges of 2R)."""
    g = 0.5 * tp.g_max(sec)
    ps = tp.pair_section(sec, g, a)
    R = sec.od / 2 * (math.sqrt(2) if sec.shape == "square" else 1.0)
    n = 1201
    c = (np.arange(n) + 0.5) / n * 2 * R - R
    h = 2 * R / n
    X, Y = np.meshgrid(c, c)
    P = np.stack([X.ravel(), Y.ravel()], axis=1)

    def inside(planes):
        return np.all([P @ nn <= o for nn, o in planes], axis=0)

    w = sec.half_extent - g
    kept = inside(_half_planes(sec, 0.0) + _strip(a, w)) & ~inside(_half_planes(sec, sec.wall) + _strip(a, w))
    area = kept.sum() * h * h
    perimeter = 2 * 4 * sec.od + 4 * 2 * R  # generous: both outlines fit in the od-square, 4 strip edges
    assert abs(area - ps.area) <= math.sqrt(2) * h * perimeter
    x, y = P[kept, 0], P[kept, 1]
    J = ps.design_frame()
    bound = math.sqrt(2) * h * perimeter * R * R
    assert abs((x * x).sum() * h * h - J[0, 0]) <= bound and abs((x * y).sum() * h * h - J[0, 1]) <= bound


def test_a_hexagon_at_90_degrees_is_cut_across_its_corners():
    """Not 'the 0° section turned': at 90° the strip |y| ≤ e − g meets the corners (R = 2e/√3 > e), so
    even as g → 0 two corner triangles go, of area √3 (R − e)² each and ∫y² = 2√3 (R⁴/12 − R e³/3 + e⁴/4)."""
    sec = HEXAGON
    e, R = sec.half_extent, sec.od / 2
    full = uncut_section(sec)
    g = 1e-12 * e
    flat, corner = tp.pair_section(sec, g, 0.0), tp.pair_section(sec, g, math.pi / 2)
    assert flat.area == pytest.approx(float(full.area), rel=1e-9)  # g → 0 across flats: the uncut section
    assert flat.J[0, 0] == pytest.approx(float(full.I), rel=1e-9)
    tri_area = math.sqrt(3) * (R - e) ** 2
    tri_yy = 2 * math.sqrt(3) * (R**4 / 12 - R * e**3 / 3 + e**4 / 4)
    assert corner.area == pytest.approx(float(full.area) - 2 * tri_area, rel=1e-9)
    assert corner.J[0, 0] == pytest.approx(float(full.I) - 2 * tri_yy, rel=1e-9)  # x' along the cut axis = +y
    assert corner.area < 0.97 * flat.area


@pytest.mark.parametrize("a", [0.0, math.pi / 2])
def test_a_square_pair_tends_to_the_uncut_section(a):
    """A square is cut across flats at 0° and 90°: g → 0 leaves the uncut (a⁴ − b⁴)/12 tensor."""
    full = uncut_section(SQUARE)
    ps = tp.pair_section(SQUARE, 1e-12, a)
    assert ps.area == pytest.approx(float(full.area), rel=1e-9)
    assert np.allclose(ps.J, float(full.I) * np.eye(2), rtol=0, atol=1e-9 * float(full.I))
    assert ps.fibre(math.pi / 4) == pytest.approx(SQUARE.od / 2 * math.sqrt(2), rel=1e-12)


def test_a_shallow_square_pattern_responds_as_the_uncut_tube():
    """g → 0 on a square tube: EI_eff = E I_full in every direction, and the peak strain per curvature
    is the uncut square's extreme fibre a/2 (|cos ψ| + |sin ψ|)."""
    tube = Tube(section=SQUARE, material=builtin("colorfabb_ht"))
    r = tx.tube_response(tube, "flat", 1e-12, 3.0, 1.0, math.pi / 2)
    I = float(uncut_section(SQUARE).I)
    assert r.EI_eff == pytest.approx(tube.E * I, rel=1e-9)
    psi = tx.DIRECTIONS
    assert r.strain_per_kappa == pytest.approx(SQUARE.od / 2 * (np.abs(np.cos(psi)) + np.abs(np.sin(psi))), rel=1e-9)


@pytest.mark.parametrize("sec", [SQUARE, HEXAGON])
def test_g_max_leaves_a_strip_one_wall_wide_and_deeper_is_refused(sec):
    g = tp.g_max(sec)
    ps = tp.pair_section(sec, g, 0.0)
    assert ps.vertices[:, 0].max() - ps.vertices[:, 0].min() == pytest.approx(sec.wall, rel=1e-12)
    with pytest.raises(ValueError, match="e − wall/2"):
        tp.pair_section(sec, g * 1.01, 0.0)
    with pytest.raises(ValueError):
        tp.pair_section(TubeSection("circle", 3.0, 0.1), 0.5, 0.0)


@pytest.mark.parametrize("sec", [SQUARE, HEXAGON])
def test_design_cut_for_polygons_meets_the_budget_or_the_strain_limit(sec):
    """The stiffest-direction EI_eff falls monotonically with g (the Brent root's premise, checked on a
    grid); a stiffness-ruled cut sits on the budget (rel 1e-9: Brent's xtol 1e-13 mm on g), a
    strain-ruled one on the strain limit, within the budget, and no shallower cut on the scan is within
    the limit."""
    tube = Tube(section=sec, material=builtin("colorfabb_ht"))
    h, gap, step = 3.0, 1.0, math.pi / 2
    gs = np.linspace(1e-6, tp.g_max(sec), 60)
    stiff = np.array([tx.stiffest(tube, "flat", g, h, gap, step) for g in gs])
    assert np.all(np.diff(stiff) < 0)
    budget = stiff[18]  # the cut at 0.3 g_max, on the rising part of the peak strain
    g, rule = tx.design_cut(tube, "flat", h, gap, step, 1e-4, 0.04, budget)
    assert rule == "stiffness share"
    assert tx.stiffest(tube, "flat", g, h, gap, step) == pytest.approx(budget, rel=1e-9)

    def peak(x, kappa):
        return float(tx.tube_response(tube, "flat", x, h, gap, step).strain_per_kappa.max()) * kappa

    kappa = 0.04 / (1.05 * peak(tp.g_max(sec), 1.0))  # within the limit at the deepest cut, not at g
    assert peak(g, kappa) > 0.04
    g2, rule2 = tx.design_cut(tube, "flat", h, gap, step, kappa, 0.04, budget)
    assert rule2 == "strain" and g2 > g
    assert peak(g2, kappa) == pytest.approx(0.04, rel=1e-9)
    assert all(peak(x, kappa) > 0.04 for x in np.linspace(g, g2, 20)[:-1])
    assert tx.stiffest(tube, "flat", g2, h, gap, step) <= budget * (1 + 1e-9)
    with pytest.raises(ValueError, match="bridges one wall thick"):
        tx.design_cut(tube, "flat", h, gap, step, 1e-4, 0.04, 0.5 * stiff[-1])


@pytest.mark.parametrize("shape", ["circle", "square", "hexagon"])
def test_an_uncut_tube_responds_as_its_closed_form(shape):
    """g = 0 is no cut at all: EI_eff = E·I of the uncut tube in every direction (isotropic for a
    circle and a regular polygon) and the strain per curvature its extreme fibre: r₁ for a circle,
    the outline's vertices projected on each bending direction (computed here) for a polygon."""
    from cppr_fab.model.outline import outer_polygon
    from cppr_fab.model.sections import uncut_section
    from cppr_fab.model.values import Material, Tube, TubeSection

    sec = TubeSection(shape, 7.0, 0.8)
    tube = Tube(sec, Material("test", 2000.0, 0.05))
    r = tx.tube_response(tube, "flat", 0.0, 3.0, 1.0, math.pi / 2)
    I = float(uncut_section(sec).I)
    assert np.allclose(r.EI_eff, 2000.0 * I, rtol=1e-12)  # regular polygons and circles: I(ψ) is isotropic
    if shape == "circle":
        assert np.allclose(r.strain_per_kappa, 3.5, rtol=0, atol=1e-15)
    else:
        v = outer_polygon(sec, 1.0)
        n = np.stack([np.cos(tx.DIRECTIONS), np.sin(tx.DIRECTIONS)], axis=-1)
        assert np.allclose(r.strain_per_kappa, np.abs(n @ v.T).max(axis=1), rtol=1e-12)
    I_min, area = tx.notch_extremes(tube, "flat", 0.0, math.pi / 2)
    assert I_min == pytest.approx(I, rel=1e-12) and area == pytest.approx(float(uncut_section(sec).area), rel=1e-12)


def test_design_cut_returns_no_cut_when_the_uncut_tube_keeps_both():
    from cppr_fab.model.values import Material, Tube, TubeSection

    for shape in ("circle", "square", "hexagon"):
        tube = Tube(TubeSection(shape, 7.0, 0.8), Material("test", 2000.0, 0.05))
        EI = tx.stiffest(tube, "flat", 0.0, 3.0, 1.0, math.pi / 2)
        fibre = float(tx.tube_response(tube, "flat", 0.0, 3.0, 1.0, math.pi / 2).strain_per_kappa.max())
        kappa = 0.5 * 0.04 / fibre  # half the strain limit at that curvature, uncut
        assert tx.design_cut(tube, "flat", 3.0, 1.0, math.pi / 2, kappa, 0.04, 1.01 * EI) == (0.0, "uncut")
        g, rule = tx.design_cut(tube, "flat", 3.0, 1.0, math.pi / 2, kappa, 0.04, 0.9 * EI)  # a real cut
        assert g > 1e-3 and rule == "stiffness share"


@pytest.mark.parametrize("g_share", [0.1, 0.4, 0.8])
def test_removed_perimeter_across_flats_and_across_a_corner(g_share):
    """The outline a flat cut removes, against closed forms: across a square's flat, the flat plus g
    on each side; across a hexagon's flat, the design model's own flat-cut arc
    (sections.flat_cut_arc_length, verified against polygon integration elsewhere); across a
    hexagon's corner, 4 (R − w) with w = e − g while the line stays on the corner's two edges (each
    meets the corner's bisector at 60°, so a line d = R − w from the corner cuts 2d off each); across
    a square's corner, 2√2 d (edges at 45° to the bisector)."""
    from cppr_fab.model.sections import flat_cut_arc_length

    g = g_share * tp.g_max(SQUARE)
    assert tp.removed_perimeter(SQUARE, g, 0.0) == pytest.approx(SQUARE.od + 2 * g, rel=1e-12)
    assert tp.removed_perimeter(SQUARE, g, math.pi / 2) == pytest.approx(SQUARE.od + 2 * g, rel=1e-12)
    g = g_share * tp.g_max(HEXAGON)
    assert tp.removed_perimeter(HEXAGON, g, 0.0) == pytest.approx(float(flat_cut_arc_length(HEXAGON, g)), rel=1e-12)
    R, w = HEXAGON.od / 2, HEXAGON.half_extent - g
    if 2 * (R - w) <= R:  # the line still crosses the corner's own two edges (side = R)
        assert tp.removed_perimeter(HEXAGON, g, math.pi / 2) == pytest.approx(4 * (R - w), rel=1e-12)
    e = SQUARE.half_extent  # a square's corner (45°) is cut even as g → 0: d = e√2 − (e − g), 2√2 d
    g = g_share * tp.g_max(SQUARE)
    assert tp.removed_perimeter(SQUARE, g, math.pi / 4) == pytest.approx(2 * math.sqrt(2) * (e * math.sqrt(2) - e + g),
                                                                         rel=1e-12)

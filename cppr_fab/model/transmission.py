"""Transmission sections: the symmetric notch pattern a later segment's tubes carry through an
earlier segment's bending region (paper Sec. V; multisegment.md, coupling).

Each transmission notch is a *pair of equal cuts on opposite sides* of the tube, so the section is
symmetric (γ̄ = 0): the segment's own tension bends nothing there. Consecutive notches are turned by
``step`` (90° by default) so that every bending direction is eased. What remains of a circular tube
at a notch is two bridges centred on the axis normal to the cut axis, each spanning the polar angles
[β, π − β] (and its mirror), where β is the half-angle of one cut:

* radial cut of arc length g: β = g / (2 r₁) (the cut edges are radial, model.md);
* flat cut of depth g: β = arccos((r₁ − g) / r₁) (the cut face meets the outer circle there).

Second moments about the centre (the centroid), K = (r₁⁴ − r₂⁴)/4, for bending *across* the cuts
(bending direction along the cut axis) and *along* them — radial cut:

    I_across = K (π − 2β − sin 2β),   I_along = K (π − 2β + sin 2β)

(flat cuts: the full tube minus two circular caps, from :func:`sections.notch_section`). In a bending
direction at angle ψ from the cut axis, I(ψ) = I_across cos²ψ + I_along sin²ψ, and the extreme
fibre is e(ψ) = r₁ max_{φ kept} cos(φ − ψ).

Series compliance (multisegment.md): over a stretch of tube the moment is the same at every notch
and gap, so the effective stiffness is the harmonic mean EI_eff = L / Σ (ℓ_s / E I_s), and the local
curvature of each part is κ_s = κ EI_eff / (E I_s), its strain κ_s e_s. The design of the cut and
its strain take one pattern period (:func:`tube_response`); the coupling in an earlier segment's
notch takes that notch's own span and the cuts in it (:func:`span_lengths`, :func:`span_stiffness`,
:func:`span_compliance` for batches of joint sets,
:class:`cppr_fab.model.robot.Coupling`). Units: mm, N/mm², rad.

Square and hexagonal tubes (flat cuts only) take the same series model with the kept section of
each notch orientation computed exactly by polygon clipping
(:mod:`cppr_fab.model.transmission_polygons`): its second-moment tensor gives I(ψ) = nᵀJn and its
vertices the extreme fibre, per orientation (a hexagon's 0° and 90° notches differ: one is cut
across flats, the other across corners), and the uncut gaps use the outline's own vertices.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cppr_fab.model import transmission_polygons as tp
from cppr_fab.model.sections import flat_cut_arc_length, notch_section, uncut_section
from cppr_fab.model.values import Tube

#: bending directions relative to the pattern's first cut axis, sampled over [0, π] (the
#: section is symmetric, so π-periodic): the worst case is taken over them and the coupled
#: stiffness interpolated between them (step 1°)
DIRECTIONS = np.linspace(0.0, np.pi, 181)


@dataclass(frozen=True)
class TransmissionSpec:
    """What a design file says about one segment's transmission (mm, rad; None: designed).

    ``h``: length of one notch along the tube; ``gap``: uncut length between consecutive notches;
    ``step``: turn between consecutive notches' cut axes; ``margin``: how far the pattern runs
    before the first and past the last bending region it serves (None: 1 mm plus the segment's
    largest |q|, so the sliding inner tube stays covered); ``share_max``: the largest allowed
    share of the transmission's stiffness in the segment it runs through; ``strain_limit``: the
    peak strain allowed at the largest curvature it must follow (None: the segment's ε_FS); ``g_outer``/``g_inner``:
    the cut size of each of the two cuts (arc length for radial cuts, depth for flat cuts), or
    None to design them.
    """

    h: float = 0.8
    gap: float = 0.2
    step: float = math.pi / 2
    margin: float | None = None
    share_max: float = 0.1
    strain_limit: float | None = None
    g_outer: float | None = None
    g_inner: float | None = None


@dataclass(frozen=True)
class Pattern:
    """A resolved transmission pattern on both tubes of one segment.

    ``s_start``/``s_end``: arc length from the robot base (= the segment's own tube coordinate) of
    the first notch's base and the last notch's end, mm. ``n`` notches of length ``h`` every
    ``h + gap``; notch j's cut axis is at polar angle j·step (j = 0 … n − 1) in the segment's frame.
    """

    s_start: float
    h: float
    gap: float
    step: float
    n: int
    g_outer: float
    g_inner: float
    cut: str

    @property
    def s_end(self) -> float:
        return self.s_start + self.n * self.h + (self.n - 1) * self.gap

    def z_bases(self) -> np.ndarray:
        """(n,) arc length of every notch base, mm."""
        return self.s_start + np.arange(self.n) * (self.h + self.gap)

    def angles(self) -> np.ndarray:
        """(n,) cut-axis angle of every notch, rad (a cut at this angle and one at angle + π)."""
        return np.mod(np.arange(self.n) * self.step, 2 * np.pi)


def orientations(step: float) -> np.ndarray:
    """Distinct cut-axis orientations (mod π) the pattern repeats over, rad."""
    k = max(1, int(round(np.pi / step))) if step > 0 else 1
    if step <= 0 or abs(k * step - np.pi) > 1e-9:
        raise ValueError(f"transmission step {math.degrees(step):.6g}° must divide 180°")
    return np.arange(k) * step


def cut_half_angle(tube: Tube, cut: str, g) -> np.ndarray:
    """β, the half-angle of one of the two cuts, rad (module docstring)."""
    r1 = tube.od / 2
    g = np.asarray(g, float)
    if cut == "radial":
        return g / (2 * r1)
    return np.arccos(np.clip((r1 - g) / r1, -1.0, 1.0))


def cut_from_half_angle(tube: Tube, cut: str, beta) -> np.ndarray:
    """Inverse of :func:`cut_half_angle`: the cut size g for half-angle β, mm."""
    r1 = tube.od / 2
    beta = np.asarray(beta, float)
    return 2 * r1 * beta if cut == "radial" else r1 * (1 - np.cos(beta))


def symmetric_moments(tube: Tube, cut: str, g) -> tuple[np.ndarray, np.ndarray]:
    """(I_across, I_along) of a tube with two equal opposite cuts of size g, mm⁴ (vectorised)."""
    r1 = tube.od / 2
    r2 = r1 - tube.wall
    g = np.asarray(g, float)
    if cut == "radial":
        beta = cut_half_angle(tube, cut, g)
        K = (r1**4 - r2**4) / 4
        return K * (np.pi - 2 * beta - np.sin(2 * beta)), K * (np.pi - 2 * beta + np.sin(2 * beta))
    full = uncut_section(tube.section)
    one = notch_section(tube.section, "flat", g)
    # moments of the removed cap about the tube centre: full minus what one cut leaves
    cap_xx = full.I - (one.I + one.area * one.gamma**2)
    cap_yy = full.I_sym - one.I_sym
    return full.I - 2 * cap_xx, full.I_sym - 2 * cap_yy


def extreme_fibre(tube: Tube, beta, psi) -> np.ndarray:
    """e(ψ): the largest distance of kept material along bending direction ψ (from the cut axis), mm."""
    r1 = tube.od / 2
    beta = np.asarray(beta, float)
    p = np.mod(np.asarray(psi, float), np.pi)
    dist = np.where(p < beta, beta - p, np.where(p > np.pi - beta, p - (np.pi - beta), 0.0))
    return r1 * np.cos(dist)


@dataclass(frozen=True)
class TubeResponse:
    """One tube's transmission behaviour over bending directions ψ (arrays over ψ)."""

    EI_eff: np.ndarray  # N·mm², harmonic mean over one pattern period
    strain_per_kappa: np.ndarray  # peak strain per unit centreline curvature, mm


def tube_response(tube: Tube, cut: str, g: float, h: float, gap: float, step: float,
                  psi: np.ndarray = DIRECTIONS) -> TubeResponse:
    """Effective stiffness and peak strain per curvature of one tube's pattern (module docstring).

    g = 0: the tube is not cut at all (:func:`design_cut`'s "uncut"), its uncut response."""
    if g == 0:
        return _uncut_response(tube, psi)
    if tube.section.shape != "circle":
        return _polygon_response(tube, g, h, gap, step, psi)
    ori = orientations(step)  # (k,)
    beta = float(cut_half_angle(tube, cut, g))
    I_x, I_y = (float(v) for v in symmetric_moments(tube, cut, g))
    rel = psi[:, None] - ori[None, :]  # (ψ, k) bending direction seen by each notch orientation
    I = I_x * np.cos(rel) ** 2 + I_y * np.sin(rel) ** 2
    E = tube.E
    I_full = float(uncut_section(tube.section).I)
    period = len(ori) * (h + gap)
    compliance = (h * np.sum(1.0 / (E * I), axis=1) + len(ori) * gap / (E * I_full)) / period
    EI_eff = 1.0 / compliance
    e_notch = extreme_fibre(tube, beta, rel)
    strain = np.maximum((EI_eff[:, None] / (E * I) * e_notch).max(axis=1),
                        EI_eff / (E * I_full) * tube.od / 2 if gap > 0 else 0.0)
    return TubeResponse(EI_eff=EI_eff, strain_per_kappa=strain)


def stiffness_tensors(tube: Tube, cut: str, g: float, step: float) -> np.ndarray:
    """(k + 1, 2, 2) bending-stiffness tensors E·J in the pattern's frame (x along notch 0's cut
    axis), N·mm²: one per notch orientation (:func:`orientations`, notch j has orientation j mod k),
    the uncut tube last. The stiffness in bending direction ψ is E·nᵀJn, n = (cos ψ, sin ψ);
    g = 0 (an uncut tube) gives the uncut tensor everywhere."""
    ori = orientations(step)
    if tube.section.shape == "circle":
        I_full = float(uncut_section(tube.section).I)
        full = np.diag([I_full, I_full])
        if g == 0:
            cuts = [full] * len(ori)
        else:
            I_x, I_y = (float(v) for v in symmetric_moments(tube, cut, g))
            rot = [np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]]) for a in ori]
            cuts = [R @ np.diag([I_x, I_y]) @ R.T for R in rot]
    else:
        full = tp.uncut_pair(tube.section).design_frame()
        cuts = [full] * len(ori) if g == 0 else [p.design_frame() for p in pair_sections(tube, g, step)]
    return tube.E * np.stack(cuts + [full])


def directional_stiffness(tensors: np.ndarray, psi) -> np.ndarray:
    """(…, k + 1) E·I of each tensor of :func:`stiffness_tensors` in bending directions ψ (…), N·mm²."""
    psi = np.asarray(psi, float)
    c, s = np.cos(psi)[..., None], np.sin(psi)[..., None]
    return tensors[:, 0, 0] * c * c + 2.0 * tensors[:, 0, 1] * c * s + tensors[:, 1, 1] * s * s


def span_lengths(pattern: Pattern, a, b, shift=0.0) -> np.ndarray:
    """(…, k + 1) how much of the tube span [a, b] (mm from the robot base) lies in the pattern's
    notches of each orientation (notch j in orientation j mod k) and, last, uncut, mm, with the
    pattern moved by ``shift`` mm along the tube (arrays broadcast). Exact for the pattern's cut
    positions."""
    K = len(orientations(pattern.step))
    a, b, shift = (np.asarray(v, float) for v in (a, b, shift))
    pitch = pattern.h + pattern.gap
    cls = np.arange(K)
    count = np.maximum(0, (pattern.n - cls + K - 1) // K)  # notches of each orientation
    # each orientation's cut length below x (both span ends at once): whole notches, then the partial one
    u = np.stack(np.broadcast_arrays(a - shift, b - shift))[..., None] - (pattern.s_start + cls * pitch)
    j = np.floor(u / (K * pitch))
    part = np.minimum(u - j * (K * pitch), pattern.h)  # into notch j of that orientation, ≥ 0
    below = np.clip(j, 0.0, count) * pattern.h + np.where((j >= 0) & (j < count), part, 0.0)
    cuts = below[1] - below[0]
    return np.concatenate([cuts, (b - a)[..., None] - cuts.sum(axis=-1, keepdims=True)], axis=-1)


def span_compliance(pattern: Pattern, EI: np.ndarray, a: np.ndarray, b: np.ndarray, shift=0.0) -> np.ndarray:
    """(n, m) ∫ ds / E I(s) over tube spans [a, b] ((n, m), mm from the robot base) for m sets whose
    notch orientations and uncut tube have the stiffness ``EI`` (k + 1, m) (:func:`directional_stiffness`),
    the pattern moved by ``shift`` (m,) mm: Σ ℓ_c / E I_c of :func:`span_lengths` in one pass, for
    batches (10⁶ joint sets), mm/(N·mm²). Sets are the last axis so that numpy's inner loops run over
    them, not over the n notches.

    The cut length below x of each orientation is piecewise linear in x with kinks at the notch
    edges, so F(x) = ∫_{s<x, cut} (1/E I_c − 1/E I_uncut) ds is too, and it is evaluated exactly: x,
    clamped to the pattern (no cut before it or past its last notch), lies ⌊x / k·pitch⌋ whole
    rounds of the k orientations (notch j has orientation j mod k) and y into the next round, where
    orientation c is cut over [c·pitch, c·pitch + h]. A span's compliance is
    (b − a) / E I_uncut + F(b) − F(a): :func:`span_lengths` up to round-off."""
    K = len(orientations(pattern.step))
    EI = np.asarray(EI, float)
    w = 1.0 / EI[:K] - 1.0 / EI[K]  # (K, m): a cut's extra compliance per length
    h, pitch = pattern.h, pattern.h + pattern.gap
    rounds = h * w.sum(axis=0)  # one notch of every orientation
    origin = pattern.s_start + np.asarray(shift, float)
    extent = (pattern.n - 1) * pitch + h

    def F(x):
        xs = np.clip(x - origin, 0.0, extent)
        quo = np.floor(xs * (1.0 / (K * pitch)))
        y = xs - quo * (K * pitch)
        out = quo * rounds
        for c in range(K):
            out += w[c] * np.clip(y - c * pitch, 0.0, h)
        return out

    return (b - a) / EI[K] + (F(b) - F(a))


def span_stiffness(lengths: np.ndarray, EI: np.ndarray) -> np.ndarray:
    """E I_eff over a span: the harmonic mean Σℓ / Σ(ℓ_c / E I_c) of :func:`span_lengths` (…, k + 1)
    and :func:`directional_stiffness` (…, k + 1), N·mm² (series compliance; module docstring)."""
    return lengths.sum(axis=-1) / np.sum(lengths / EI, axis=-1)


def _uncut_response(tube: Tube, psi: np.ndarray) -> TubeResponse:
    """An uncut tube over bending directions ψ: EI_eff = E·I(ψ), strain per curvature = its extreme
    fibre e(ψ) (r₁ for a circle; the outline's vertices for a square or hexagon)."""
    psi = np.asarray(psi, float)
    if tube.section.shape == "circle":
        ones = np.ones_like(psi)
        return TubeResponse(EI_eff=tube.E * float(uncut_section(tube.section).I) * ones,
                            strain_per_kappa=tube.od / 2 * ones)
    full = tp.uncut_pair(tube.section)
    return TubeResponse(EI_eff=tube.E * full.moment(psi), strain_per_kappa=full.fibre(psi))


def pair_sections(tube: Tube, g: float, step: float) -> list[tp.PairSection]:
    """A square or hexagonal tube's kept section at each distinct notch orientation (flat cuts of depth g, mm)."""
    return [tp.pair_section(tube.section, g, float(a)) for a in orientations(step)]


def _polygon_response(tube: Tube, g: float, h: float, gap: float, step: float, psi: np.ndarray) -> TubeResponse:
    """:func:`tube_response` of a square or hexagonal tube: each orientation's exact pair section."""
    pairs = pair_sections(tube, g, step)
    rel = psi[:, None] - np.array([p.angle for p in pairs])[None, :]  # (ψ, k)
    I = np.column_stack([p.moment(rel[:, j]) for j, p in enumerate(pairs)])
    e_notch = np.column_stack([p.fibre(rel[:, j]) for j, p in enumerate(pairs)])
    full = tp.uncut_pair(tube.section)
    E, I_full = tube.E, full.moment(psi)
    period = len(pairs) * (h + gap)
    compliance = (h * np.sum(1.0 / (E * I), axis=1) + len(pairs) * gap / (E * I_full)) / period
    EI_eff = 1.0 / compliance
    strain = np.maximum((EI_eff[:, None] / (E * I) * e_notch).max(axis=1),
                        EI_eff / (E * I_full) * full.fibre(psi) if gap > 0 else 0.0)
    return TubeResponse(EI_eff=EI_eff, strain_per_kappa=strain)


def pair_area(tube: Tube, cut: str, g: float) -> float:
    """Area a circular tube keeps at a notch of two equal opposite cuts of size g, mm²: the two
    bridges (π − 2β)(r₁² − r₂²) for radial cuts, the tube less both caps for flat ones."""
    if cut == "radial":
        r1, r2 = tube.od / 2, tube.od / 2 - tube.wall
        return (math.pi - 2 * float(cut_half_angle(tube, cut, g))) * (r1**2 - r2**2)
    full, one = uncut_section(tube.section), notch_section(tube.section, "flat", g)
    return float(full.area - 2 * (full.area - one.area))


def cut_width(section, cut: str, g: float, psi: float) -> float:
    """Outer perimeter one transmission cut of size g (mm) centred at angle ψ (rad) removes, mm:
    g for a radial cut, the flat cut's arc on a circle (:func:`sections.flat_cut_arc_length`), and
    on a square or hexagon the outline beyond the cut line at that angle, across a flat or a corner
    (:func:`transmission_polygons.removed_perimeter`)."""
    if cut == "radial":
        return float(g)
    if section.shape == "circle":
        return float(flat_cut_arc_length(section, g))
    return tp.removed_perimeter(section, g, psi)


def notch_extremes(tube: Tube, cut: str, g: float, step: float) -> tuple[float, float]:
    """(I_min, A_min): the least second moment over every bending direction and notch orientation
    (mm⁴, Euler buckling of one notch) and the least kept area over the orientations (mm²); g = 0:
    the uncut tube's."""
    if g == 0:
        if tube.section.shape == "circle":
            full = uncut_section(tube.section)
            return float(full.I), float(full.area)
        full_p = tp.uncut_pair(tube.section)
        return float(np.linalg.eigvalsh(full_p.J)[0]), full_p.area
    if tube.section.shape == "circle":
        I_x, I_y = (float(v) for v in symmetric_moments(tube, cut, g))
        return min(I_x, I_y), pair_area(tube, cut, g)
    pairs = pair_sections(tube, g, step)
    return (min(float(np.linalg.eigvalsh(p.J)[0]) for p in pairs), min(p.area for p in pairs))


def stiffest(tube: Tube, cut: str, g: float, h: float, gap: float, step: float) -> float:
    """EI_eff in the stiffest bending direction, N·mm² (what the coupled moment balance uses)."""
    return float(tube_response(tube, cut, g, h, gap, step).EI_eff.max())


def deepest_cut(tube: Tube, cut: str) -> float:
    """The deepest transmission cut g, mm: bridges one wall thick (:func:`design_cut`'s rule), i.e.
    β = π/2 − wall/(2 r₁) on a circle and e − wall/2 on a square or hexagon; ≤ 0 when none fits."""
    if tube.section.shape != "circle":
        return tp.g_max(tube.section)
    beta_max = _beta_max(tube)
    return float(cut_from_half_angle(tube, cut, beta_max)) if beta_max > 0 else 0.0


def _beta_max(tube: Tube) -> float:
    """Largest half-angle of a circle's transmission cut, rad: each bridge keeps an outer arc of one wall."""
    return np.pi / 2 - tube.wall / tube.od


def design_cut(tube: Tube, cut: str, h: float, gap: float, step: float, kappa_max: float,
               strain_limit: float, EI_budget: float) -> tuple[float, str]:
    """The shallowest cut (mm) whose stiffest-direction EI_eff is within ``EI_budget`` (N·mm²) and
    whose peak strain at ``kappa_max`` (1/mm) is within ``strain_limit``; and which rule decided.

    EI_eff falls monotonically as the cut deepens: a 1-D root in the cut half-angle β (Brent).
    The peak strain is *not* monotone: cutting concentrates the curvature into the notches (in a
    diagonal bending direction both orientations are stiff, so the strain rises above the uncut
    κ r₁ for medium cuts and falls again as the bridges narrow), so from the stiffness cut deeper
    cuts are scanned (256 steps) for the first within the strain limit, then refined by Brent.
    The deepest cut leaves bridges one wall thick (the design method's backbone rule): for circles
    each bridge keeps an outer arc of one wall (β ≤ π/2 − wall/(2 r₁)); square and hexagonal tubes
    (flat cuts, searched in g ∈ (0, e − wall/2], :func:`transmission_polygons.g_max`) keep a strip
    at least one wall wide in every orientation. When the uncut tube already keeps both, the
    answer is (0.0, "uncut"): that tube gets no transmission cuts (g = 0 means so everywhere: the
    model, the meshes, the laser files, the verification). Raises ValueError with the numbers when
    no cut meets both.
    """
    if tube.section.shape != "circle":  # flat cuts; the search runs in g itself, up to e − wall/2
        gm = tp.g_max(tube.section)
        if gm <= 0:
            raise ValueError("tube too small for a symmetric transmission cut")
        fibre = float(tp.uncut_pair(tube.section).fibre(DIRECTIONS).max())
        return _search(lambda g: g, tube, cut, h, gap, step, kappa_max, strain_limit, EI_budget,
                       1e-9 * tube.section.half_extent, gm, fibre)
    r1 = tube.od / 2
    beta_max = _beta_max(tube)
    if beta_max <= 0:
        raise ValueError("tube too small for a symmetric transmission cut")

    def g_of(beta):
        return float(cut_from_half_angle(tube, cut, beta))

    return _search(g_of, tube, cut, h, gap, step, kappa_max, strain_limit, EI_budget, 1e-9, beta_max, r1)


def _search(g_of, tube: Tube, cut: str, h: float, gap: float, step: float, kappa_max: float,
            strain_limit: float, EI_budget: float, lo: float, hi: float, fibre: float) -> tuple[float, str]:
    """:func:`design_cut`'s search over a cut parameter t in [lo, hi] (β for circles, g for
    polygons) with cut size ``g_of(t)`` mm; ``fibre`` is the uncut tube's extreme fibre, mm."""
    from scipy.optimize import brentq

    def f_strain(t):
        return tube_response(tube, cut, g_of(t), h, gap, step).strain_per_kappa.max() * kappa_max - strain_limit

    def f_stiff(t):
        return stiffest(tube, cut, g_of(t), h, gap, step) - EI_budget

    if f_stiff(hi) > 0:
        raise ValueError(f"even the deepest symmetric cut (bridges one wall thick) leaves EI_eff = "
                         f"{f_stiff(hi) + EI_budget:.4g} N·mm² above the share budget {EI_budget:.4g} N·mm²; "
                         "use longer notches, shorter gaps or a larger share_max")
    if f_stiff(lo) <= 0:
        uncut = tube_response(tube, cut, 0.0, h, gap, step).strain_per_kappa.max() * kappa_max
        if uncut <= strain_limit:  # the uncut tube keeps both: no cut at all, not a sliver of the least one
            return 0.0, "uncut"
        t = lo
    else:
        t = brentq(f_stiff, lo, hi, xtol=1e-13)
    if f_strain(t) <= 0:
        return g_of(t), "stiffness share"
    grid = np.linspace(t, hi, 257)
    vals = np.array([f_strain(b) for b in grid])
    ok = np.nonzero(vals <= 0)[0]
    if ok.size == 0:
        raise ValueError(f"no cut keeps the peak strain at the largest curvature {kappa_max:.4g} 1/mm within "
                         f"{strain_limit:.4g}: the least is {vals.min() + strain_limit:.4g} (uncut tube "
                         f"{kappa_max * fibre:.4g}); lower that segment's curvature or raise the transmission's "
                         "strain_limit")
    i = int(ok[0])
    return g_of(brentq(f_strain, grid[i - 1], grid[i], xtol=1e-13)), "strain"

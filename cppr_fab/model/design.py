"""Notch-pattern design from a desired curve (paper Section III, eqs 14–22).

1. Sampling (eqs 14–15): n segments of length L/n, each a notch of centreline length
   l = (1 − β) L/n followed by a rigid part c = β L/n; κ_j makes the end of segment j lie on the
   normal to the desired curve at s_{j+1}.
2. Depths (eqs 18–21), at most the deepest cut each tube's minimum backbone allows (Sec. VI,
   :mod:`cppr_fab.model.backbone`; past the bore into a solid strip): equal flexural rigidity
   E_o I_o = E_i I_i per notch (eq 20) ties g_i to g_o. The paper's benchmark iteration finds the
   stiffest pattern whose peak strain at the desired curve is exactly ε_FS. Its fixed point has a closed description used here directly: notch j
   alone, cut so its peak strain is ε_FS, needs tension τ*_j; every notch must carry the same τ
   (no friction), deeper cuts need less tension, so the largest feasible τ is min_j τ*_j and that
   notch is the benchmark m. Every other notch is then cut to need exactly τ_m at its κ_j —
   the exact form of eq 19 (eq 7 instead of the small-curvature α_j), so simulating the design at
   its q returns the desired κ_j.
3. φ (eq 22), h = l (1 − γ_o κ) (eq 10), q (eq 8) and τ (eq 7).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from cppr_fab.model import as_built
from cppr_fab.model import mechanics as mech
from cppr_fab.model.backbone import backbone_extent, backbone_source, deepest_cut, min_backbone
from cppr_fab.model.errors import InfeasibleDesign, Problem
from cppr_fab.model.values import Design, NotchRow, NotchTable
from cppr_fab.model.roots import exact_root, find_roots, newton_roots
from cppr_fab.model.sections import cut_limits, notch_section

if TYPE_CHECKING:
    from cppr_fab.model import curves

_GRID = 1025  # depth tabulation used to bracket the roots; refined to machine precision after


@dataclass(frozen=True)
class Resolved:
    """A design with its notch table and the numbers at its design actuation.

    For target designs the design point is the desired curve (eq 8); for notch-table designs it
    is the pull at which the peak strain reaches ε_FS.
    """

    design: Design
    kappa: np.ndarray  # centreline curvature per notch at the design point, 1/mm
    q: float  # mm
    tau: float  # N
    strain: np.ndarray  # (n, 4) edge strains at the design point
    benchmark: int  # 0-based index of the notch at the strain limit
    curve: "curves.PlanarCurve | None" = None  # the desired curve, when known
    samples: np.ndarray | None = None  # (n + 1, 2) desired points p_d(s_j), x and z, mm
    warnings: tuple[str, ...] = ()


# --------------------------------------------------------------------------- sampling (eq 15)


def sample_curvatures(curve: "curves.PlanarCurve", n: int, beta: float):
    """Desired notch curvatures κ_j (n,), notch centreline length l, rigid length c (eqs 14–15)
    and warnings.

    For each segment in turn, κ_j zeroes the error of the segment's end normal to the desired
    curve at s_{j+1}; of several roots the one nearest the heading-based guess
    (θ_d(s_{j+1}) − θ_j) / l is taken. When no curvature within one turn per notch length zeroes
    it, the heading guess is used and a warning says so.
    """

    L = curve.length
    l, c = (1 - beta) * L / n, beta * L / n
    s = np.arange(n + 1) * (L / n)
    pd = curve.point(s)
    th_d = curve.heading(s)
    x = z = th = 0.0
    kappa = np.zeros(n)
    warnings = []
    grid = np.linspace(-2 * np.pi / l, 2 * np.pi / l, 801)
    for j in range(n):
        nx, nz = np.cos(th_d[j + 1]), -np.sin(th_d[j + 1])  # the desired curve's normal at s_{j+1}
        tx, tz = pd[j + 1]
        c0, s0 = np.cos(th), np.sin(th)

        def err(k, x=x, z=z, th=th, c0=c0, s0=s0, nx=nx, nz=nz, tx=tx, tz=tz):
            u, w, a = mech._bend(np.asarray(k, float), l)
            xe = x + c0 * u + s0 * w + c * np.sin(th + a)
            ze = z - s0 * u + c0 * w + c * np.cos(th + a)
            return nx * (xe - tx) + nz * (ze - tz)

        e = err(grid)
        idx = np.nonzero(np.sign(e[:-1]) * np.sign(e[1:]) <= 0)[0]
        guess = (th_d[j + 1] - th) / l
        if idx.size == 0:
            kappa[j] = guess
            warnings.append(f"notch {j + 1}: no curvature puts the segment's end on the desired curve's normal at "
                            f"s = {s[j + 1]:.4g} mm; used the heading estimate κ = {guess:.4g} 1/mm")
        else:
            # only brackets that can hold the root nearest the guess: none lies farther than the far end
            # of any bracket (usually one bracket is left)
            lo, hi = grid[idx], grid[idx + 1]
            near = np.maximum(0.0, np.maximum(lo - guess, guess - hi))
            far = np.maximum(np.abs(lo - guess), np.abs(hi - guess))
            roots = np.array([exact_root(err, grid[i], grid[i + 1]) for i in idx[near <= far.min()]])
            kappa[j] = roots[np.argmin(np.abs(roots - guess))]
        u, w, a = mech._bend(np.array(kappa[j]), np.array(l))
        c0, s0 = np.cos(th), np.sin(th)
        x, z, th = (x + c0 * u + s0 * w + c * np.sin(th + a), z - s0 * u + c0 * w + c * np.cos(th + a), th + a)
    return kappa, l, c, warnings


# --------------------------------------------------------------------------- depths (eqs 18–21)


@dataclass(frozen=True)
class _Pair:
    """Notch-pair quantities for outer depths g_o (n,) at desired curvatures κ (n,)."""

    g_o: np.ndarray
    g_i: np.ndarray
    so: object
    si: object
    strain: np.ndarray  # (n, 4)
    tau: np.ndarray  # (n,)


class _Tubes:
    """Equal-EI depth relation and pair evaluation for one design (eq 20)."""

    def __init__(self, design: Design):
        from scipy.interpolate import PchipInterpolator

        self.d = design
        o, i = design.outer.section, design.inner.section
        cut = design.cut
        self.go_max = deepest_cut(o, cut, min_backbone(design, "outer"))
        self.gi_max = deepest_cut(i, cut, min_backbone(design, "inner"))
        problems = [Problem(backbone_source(design, w), f"the {w} tube's minimum backbone {min_backbone(design, w):.4g} mm "
                            f"is not below its uncut backbone {backbone_extent(sec, cut):.4g} mm: no notch can be cut")
                    for w, sec, g in (("outer", o, self.go_max), ("inner", i, self.gi_max)) if not g > 0]
        if problems:
            raise InfeasibleDesign(problems)
        self.g_lim = cut_limits(i, cut)[1] * (1 - 1e-12)  # the section model's own limit, beyond gi_max
        self.gi_grid = np.linspace(0.0, self.gi_max, _GRID)
        self.EIi_grid = design.inner.E * notch_section(i, cut, self.gi_grid).I  # decreasing
        self.EIi_full = self.EIi_grid[0]
        # the start of the eq 20 solve: g against −EI (x must increase), monotone as the table is
        self._inverse_pchip = PchipInterpolator(-self.EIi_grid, self.gi_grid)

    def _inverse(self, EI):
        return self._inverse_pchip(-EI)

    def inner_depth(self, EI_target: np.ndarray) -> np.ndarray:
        """g_i with E_i I_i(g_i) = EI_target (NaN where the uncut inner tube is too soft).

        A monotone cubic (PCHIP) inverse of the tabulated E_i I_i(g) gives a start within ~1e-5 mm
        (~1e-7 away from the kink where a flat cut reaches the bore); secant steps on the exact
        section model (``scipy.optimize.newton`` without a derivative, vectorised) then converge
        superlinearly, also across that kink, where the table's slope would mislead Newton steps.
        """
        EI_target = np.asarray(EI_target, float)
        ok = (EI_target < self.EIi_full) & (EI_target > self.EIi_grid[-1])
        t = np.where(ok, EI_target, self.EIi_full)
        g0 = np.clip(self._inverse(t), 0.0, self.gi_max)
        E, sec, cut = self.d.inner.E, self.d.inner.section, self.d.cut
        g_lim = self.g_lim

        def residual(g, t):  # the secant's trial points may step past the ends of the depth range
            return E * notch_section(sec, cut, np.clip(g, 0.0, g_lim)).I - t

        # steps stop below 1e-12 mm, far below any fabrication scale
        g, converged = newton_roots(residual, g0, args=(t,), tol=1e-12, maxiter=50)
        if not converged:
            raise ArithmeticError("equal flexural rigidity (eq 20): the inner depth did not converge")
        return np.where(ok, np.clip(g, 0.0, self.gi_max), np.nan)

    def pair(self, g_o: np.ndarray, kappa: np.ndarray, sign: np.ndarray) -> _Pair:
        d = self.d
        so = notch_section(d.outer.section, d.cut, g_o)
        g_i = self.inner_depth(d.outer.E * so.I)
        si = notch_section(d.inner.section, d.cut, np.nan_to_num(g_i, nan=0.0))
        gamma_o, gamma_i = -sign * so.gamma, sign * si.gamma
        ko = kappa / (1 - gamma_o * kappa)
        ki = kappa / (1 - gamma_i * kappa)
        strain = np.stack([np.abs(ko) * so.e_backbone, np.abs(ko) * so.e_cut,
                           np.abs(ki) * si.e_backbone, np.abs(ki) * si.e_cut], axis=-1)
        tau = (d.outer.E * so.I * ko + d.inner.E * si.I * ki) / (gamma_i - gamma_o)
        tau = np.where(np.isnan(g_i), np.nan, tau)
        return _Pair(g_o=g_o, g_i=g_i, so=so, si=si, strain=strain, tau=tau)


def design_depths(design: Design, kappa: np.ndarray) -> tuple[np.ndarray, np.ndarray, int, float]:
    """Outer and inner cut sizes (n,) for desired curvatures κ_j, the benchmark index and τ_m (N).

    Raises InfeasibleDesign naming the notch when the strain limit cannot be met at any depth
    or eq 20 has no solution.
    """
    eps = design.strain_design
    kappa = np.asarray(kappa, float)
    n = kappa.size
    sign = np.where(kappa >= 0, 1.0, -1.0)
    problems = []
    zero = np.nonzero(kappa == 0)[0]
    for j in zero:
        problems.append(Problem("target", f"notch {j + 1}: desired curvature is 0; a notch cannot stay "
                                "straight under tension — change n or beta so no sample sits on an inflection"))
    if problems:
        raise InfeasibleDesign(problems)
    tubes = _Tubes(design)
    g_grid = np.linspace(tubes.go_max / _GRID, tubes.go_max, _GRID)
    # tabulate every notch over the depth grid: (n, G)
    G = g_grid.size
    tab = tubes.pair(g_grid, kappa[:, None], sign[:, None])  # sections once on the grid, broadcast over notches
    S = tab.strain.max(axis=-1)
    T = tab.tau
    valid = ~np.isnan(T)
    if not valid.any():
        raise InfeasibleDesign(Problem("inner_tube", "equal flexural rigidity (eq 20) has no solution: the "
                                       "uncut inner tube is softer than any outer notch"))
    first = valid.argmax(axis=1)  # first depth where eq 20 has a solution
    ok = (S <= eps) & valid
    for j in range(n):
        if not ok[j].any():
            k = G - 1
            problems.append(Problem(f"notch {j + 1}", f"strain limit unreachable: at the deepest cut "
                                    f"g_o = {g_grid[k]:.4g} mm the peak strain is {S[j, k]:.4g} > ε_FS = {eps:.4g} "
                                    f"(κ = {kappa[j]:.4g} 1/mm, outer backbone ≥ {min_backbone(design, 'outer'):.4g} mm); "
                                    "use a larger n, a longer curve, a thinner tube, a more compliant material or "
                                    "a narrower min_backbone_mm"))
    if problems:
        raise InfeasibleDesign(problems)
    k_ok = ok.argmax(axis=1)
    # depth where eq 20 first has a solution: refine between first-1 and first
    g_min = g_grid[first]
    need = first > 0
    if need.any():
        EIi_full = tubes.EIi_full

        def f_min(g):
            return design.outer.E * notch_section(design.outer.section, design.cut, g).I - EIi_full

        g_min = g_min.copy()
        for k in np.unique(first[need]):  # one depth for all notches: where eq 20 holds does not depend on κ
            g_min[first == k] = exact_root(f_min, g_grid[k - 1], g_grid[k])
        g_min = g_min * (1 + 1e-12)
    # g*_j: shallowest depth meeting the strain limit
    limited = k_ok > first
    lo = np.where(limited, g_grid[np.maximum(k_ok - 1, 0)], g_min)
    lo = np.maximum(lo, g_min)
    hi = g_grid[k_ok]

    def f_strain(g, kappa, sign):  # elementwise: scipy passes the unconverged notches' κ and sign
        return tubes.pair(g, kappa, sign).strain.max(axis=-1) - eps

    g_star = g_min.copy()
    g_star[limited] = find_roots(f_strain, lo[limited], hi[limited], args=(kappa[limited], sign[limited]))
    star = tubes.pair(g_star, kappa, sign)
    tau_star = np.abs(star.tau)
    m = int(np.argmin(tau_star))
    if not limited[m]:
        raise InfeasibleDesign(Problem(f"notch {m + 1}", f"desired curvature {kappa[m]:.4g} 1/mm is too small for "
                                       "equal flexural rigidity (eq 20): even an uncut inner tube is softer than "
                                       f"the outer notch the strain limit allows (outer depth must be ≥ {g_min[m]:.4g} mm "
                                       "for eq 20, leaving no inner notch); move the samples off the inflection "
                                       "(change n or beta) or use a stiffer inner tube"))
    tau_m = tau_star[m]

    def f_tau(g, kappa, sign):
        return np.abs(tubes.pair(g, kappa, sign).tau) - tau_m

    # τ_j(g) falls with depth: bracket each notch's root from the table on [g*_j, g_max]
    above = (g_grid[None, :] > g_star[:, None]) & (np.abs(T) <= tau_m)
    above[m] = True
    none = ~above.any(axis=1)
    if none.any():
        raise InfeasibleDesign([Problem(f"notch {j + 1}", f"cannot match the benchmark tension {tau_m:.4g} N "
                                        "even at the deepest cut") for j in np.nonzero(none)[0]])
    k = above.argmax(axis=1)
    lo = np.maximum(g_star, g_grid[np.maximum(k - 1, 0)])
    hi = np.maximum(g_grid[k], lo)
    lo[m] = hi[m] = g_star[m]  # the benchmark keeps its depth (f_tau is 0 there up to round-off)
    g_o = np.where(np.arange(n) == m, g_star, 0.0)
    rest = np.arange(n) != m
    g_o[rest] = find_roots(f_tau, lo[rest], hi[rest], args=(kappa[rest], sign[rest]))
    final = tubes.pair(g_o, kappa, sign)
    return g_o, final.g_i, m, float(tau_m)


# --------------------------------------------------------------------------- the whole method


def design_from_target(design: Design) -> Resolved:
    """Run the Section III method on a target design; returns the complete notch-table design."""
    from cppr_fab.model import curves

    t = design.target
    if t is None:
        raise ValueError("design_from_target needs a target design")
    curve = curves.tabulate(t.curve)
    kappa, l, c, sample_warnings = sample_curvatures(curve, t.n, t.beta)
    limit = 1.0 / design.outer.section.half_extent  # the paper's 2/OD for circles (Sec. III-C)
    over = np.nonzero(np.abs(kappa) >= limit)[0]
    if over.size:
        raise InfeasibleDesign([Problem(f"notch {j + 1}", f"desired curvature |κ| = {abs(kappa[j]):.4g} 1/mm is at "
                                        f"or beyond self-contact 1/e = {limit:.4g} 1/mm (2/OD for a circle); lengthen the curve or "
                                        "raise n") for j in over])
    g_o, g_i, m, tau = design_depths(design, kappa)
    sign = np.where(kappa >= 0, 1.0, -1.0)
    so = notch_section(design.outer.section, design.cut, g_o)
    h = l * (1 + sign * so.gamma * kappa)  # eq 10 with γ_o = −sign γ̄_o
    rows = tuple(NotchRow(h=float(h[j]), g_outer=float(g_o[j]), g_inner=float(g_i[j]),
                          phi_outer=float(np.pi) if sign[j] > 0 else 0.0) for j in range(t.n))
    resolved = dataclasses.replace(design, notches=NotchTable(c=float(c), rows=rows))
    p = mech.notch_pairs(resolved)
    ko = mech.kappa_o_from_centreline(p, kappa)
    q = float(np.sum(p.d * p.h * ko))  # eq 8
    # the depths make every notch carry the benchmark's tension at its desired curvature (eq 7), so the
    # equilibrium at q is the one under that tension: no second root find (tests simulate at q)
    state = mech.state_from_tension(p, [float(mech.tension_from_kappa_o(p, ko)[m])])
    strain = mech.edge_strains(p, state)[0]
    s = np.arange(t.n + 1) * (curve.length / t.n)
    return Resolved(design=resolved, kappa=kappa, q=q, tau=float(state.tau[0]), strain=strain, benchmark=m,
                    curve=curve, samples=curve.point(s), warnings=tuple(sample_warnings))


def fit_default_sizes(design: Design) -> Design:
    """Shrink default ridge and laser-mark lengths to fit the shortest rigid part (mm).

    The defaults scale with the tube; a dense notch pattern can have rigid parts shorter than that,
    and a default must never make a design unbuildable. Sizes the design file gave are kept (the
    checks then report them if they do not fit).
    """
    nt = design.notches
    given = design.extras.get("given", {})
    rigid = [design.base_length, nt.c + design.tip_length] + ([nt.c] if nt.n > 1 else [])
    room = min(rigid)
    out = design
    if "length" not in given.get("ridges", ()) and out.ridges.length > 0.5 * room:
        out = dataclasses.replace(out, ridges=dataclasses.replace(out.ridges, length=round(0.5 * room, 6)))
    laser = out.fabrication.laser
    if laser and "mark_length_mm" not in given.get("laser", ()):
        fit = round(0.8 * room - laser.get("mark_gap_mm", 0.0), 6)
        if 0 < fit < laser["mark_length_mm"]:
            fab = dataclasses.replace(out.fabrication, laser={**laser, "mark_length_mm": fit})
            out = dataclasses.replace(out, fabrication=fab)
    return out


def resolve(design: Design) -> Resolved:
    """A notch-table design as is (design point: pull to ε_FS), or a target design designed.

    Default ridge and mark lengths are fitted to the rigid parts (:func:`fit_default_sizes`).
    """
    if design.notches is None:
        r = design_from_target(design)
        as_built.terms(r.design)  # a calibration block's bounds depend on the notch table
        return dataclasses.replace(r, design=fit_default_sizes(r.design))
    as_built.terms(design)
    design = fit_default_sizes(design)
    p = mech.notch_pairs(design)
    tau = mech.tension_at_strain(p, design.strain_design, +1)
    state = mech.state_from_tension(p, [tau])
    strain = mech.edge_strains(p, state)[0]
    curve_spec = design.extras.get("desired_curve")
    curve = None
    if curve_spec is not None:
        from cppr_fab.model import curves

        curve = curves.tabulate(curve_spec)
    return Resolved(design=design, kappa=state.kappa[0], q=float(state.q[0]), tau=tau, strain=strain,
                    benchmark=int(np.argmax(strain.max(axis=1))), curve=curve)

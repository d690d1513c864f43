"""Planar statics of one CPPR segment under external load at fixed actuation q (docs/loads.md).

The segment is a chain of **pieces** in the base frame (origin at the outer tube's proximal end,
bending plane x–z, heading θ from +z toward +x): the rigid base (``base_length``), then for every
notch j its ``k`` constant-curvature **elements** of material length h_j / k followed by its rigid
part c (the last one also carries ``tip_length``). Rigid parts are rigid, as in the paper.

Unknowns: the outer-tube curvature κ_o,e of every free element and the change Δτ of the inner
tube's tension from the unloaded state (τ = τ₀ + Δτ). Equations (eqs 4, 7–10 extended):

* moment balance at every element's midpoint, about the centreline point, in the deformed shape:
  E_o I_o κ_o + E_i I_i κ_o / (1 − d κ_o) [+ EI_t κ] = τ d + N γ_o + m_ext, where m_ext is the
  moment (about y) of every load distal to the midpoint and N their axial resultant along the
  local tangent (the outer tube carries N − τ, the inner τ: no friction, τ set by the actuator);
* the length constraint at the actuator, first order in the axial strains and counted from the
  unloaded state (so zero load is today's model exactly):
  Σ_e d h_e (κ_o,e − κ_o,e⁰) + Δτ Σ_inner ℓ/(E_i A_i) − Σ_outer ℓ Δε_o + Δτ / k_act = 0,
  Δε_o = (N − Δτ) / (E_o A_o) over every outer piece (notched A in the elements, full elsewhere).

Geometry: an element has centreline curvature κ = κ_o / (1 + γ_o κ_o) (eq 9), turning a = κ l₀
with l₀ = h_e / (1 − γ_o κ) (eq 10), and length l₀ + h_e Δε_o; a rigid piece of length ℓ is
ℓ (1 + Δε_o) long. The stacked balance is solved with ``scipy.optimize.root`` (hybr) from the
unloaded solution with an exact complex-step Jacobian (one vectorised call), and by load
continuation when a full step fails. Units: mm, N, N·mm, N/mm², rad.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from cppr_fab.model import loads as ld
from cppr_fab.model import mechanics as mech
from cppr_fab.model.sections import uncut_section

_H = 1e-30  # complex step: exact first derivatives to round-off at any step this small
#: elements per notch by default: the tip then lies within 0.005 % of the deflection of the Kirchhoff
#: rod's at loads up to the strain capacity (docs/loads.md, convergence table)
DEFAULT_K = 4


class EquilibriumLost(ArithmeticError):
    """The loaded solve found no static state; ``fraction`` of the load last converged."""

    def __init__(self, fraction: float, state: "Loaded | None"):
        super().__init__(f"no static equilibrium beyond {fraction:.4g} of the load")
        self.fraction = fraction
        self.state = state


@dataclass(frozen=True)
class Chain:
    """One segment discretised for statics: per-piece (Np,) and per-element (E,) arrays.

    Pieces in order from the base; ``elem`` (E,) the piece index of every element, ``notch`` (E,) its
    notch (0-based), ``free`` (E,) whether it may bend (notch 1 is held straight when the unloaded
    pair is pushed, Sec. II-E). ``flex_o`` (Np,) 1/(E_o A_o) of each piece (1/N); ``C_i`` the inner
    tube's axial compliance Σ ℓ/(E_i A_i) from the tip to the actuator plus 1/k_act (mm/N);
    ``wpm`` (Np,) the two tubes' mass per length (kg/mm) or None without densities.
    """

    pairs: mech.NotchPairs
    k: int
    starts: np.ndarray
    lengths: np.ndarray
    is_elem: np.ndarray
    elem: np.ndarray
    notch: np.ndarray
    flex_o: np.ndarray
    C_i: float
    wpm: np.ndarray | None
    q: float
    tau0: float
    ko0: np.ndarray  # (E,) unloaded κ_o
    free: np.ndarray
    density_problem: str = ""

    @property
    def length(self) -> float:
        """S: arc length of the undeformed robot from the base to the tip, mm."""
        return float(self.starts[-1] + self.lengths[-1])

    @property
    def E(self) -> int:
        return int(self.elem.size)

    @cached_property
    def per_element(self) -> "PerElement":
        """The pair's per-element constants the residual reads on every call (indexed once)."""
        p, j = self.pairs, self.notch
        EIo, EIi, d = p.EI_o[j], p.EI_i[j], p.d[j]
        h_e = self.lengths[self.elem]
        return PerElement(gamma_o=p.gamma_o[j], h_e=h_e, EI_o=EIo, EI_i=EIi, d=d, EI_sum=EIo + EIi, d_h=d * h_e,
                          EI_t=None if p.EI_t is None else p.EI_t[..., j])


@dataclass(frozen=True)
class PerElement:
    """(E,) constants of a :class:`Chain`'s elements: γ_o (mm), material length h_e (mm), E_o I_o,
    E_i I_i and their sum (N·mm²), d (mm), d·h_e (mm²) and EI_t (N·mm², None without; (B, E) when the pairs carry a joint set per row)."""

    gamma_o: np.ndarray
    h_e: np.ndarray
    EI_o: np.ndarray
    EI_i: np.ndarray
    d: np.ndarray
    EI_sum: np.ndarray
    d_h: np.ndarray
    EI_t: np.ndarray | None


def chain(design, q: float, k: int = DEFAULT_K, pairs: mech.NotchPairs | None = None,
          actuator_stiffness: float | None = None) -> Chain:
    """Discretise a resolved notch-table ``design`` at actuation q (mm) into k elements per notch.

    ``pairs`` overrides :func:`mechanics.notch_pairs` (coupled pairs of a robot, or a hand-built
    pair); ``actuator_stiffness`` (N/mm, None: rigid) adds 1/k_act to the axial compliance.
    Raises ValueError for a q the model cannot reach (:func:`mechanics.solve_q`).
    """
    p = pairs if pairs is not None else mech.notch_pairs(design)
    if k < 1:
        raise ValueError(f"k (elements per notch) must be ≥ 1, got {k}")
    if p.EI_t is not None and np.ndim(p.EI_t) == 2:
        raise ValueError("statics takes one joint set: pass pairs with EI_t of shape (n,)")
    st = mech.solve_q(p, [q]) if q != 0.0 else mech.state_from_tension(p, [0.0])
    n = p.n
    lengths, is_elem = [float(design.base_length)], [False]
    for j in range(n):
        lengths += [p.h[j] / k] * k + [p.c + (design.tip_length if j == n - 1 else 0.0)]
        is_elem += [True] * k + [False]
    lengths, is_elem = np.array(lengths), np.array(is_elem)
    starts = np.concatenate([[0.0], np.cumsum(lengths)[:-1]])
    elem = np.flatnonzero(is_elem)
    notch = np.repeat(np.arange(n), k)
    uo, ui = uncut_section(design.outer.section), uncut_section(design.inner.section)
    A_o = np.full(lengths.size, float(uo.area))
    A_i = np.full(lengths.size, float(ui.area))
    A_o[elem], A_i[elem] = p.area_o[notch], p.area_i[notch]
    flex_o = 1.0 / (p.E_o * A_o)
    C_i = float(np.sum(lengths / (p.E_i * A_i))) + design.inner_extension / (p.E_i * float(ui.area))
    if actuator_stiffness is not None:
        C_i += 1.0 / float(actuator_stiffness)
    wpm, problem = None, ""
    try:
        rho_o = ld.density(design.outer.material, "outer") * ld.KG_MM3_PER_G_CM3
        rho_i = ld.density(design.inner.material, "inner") * ld.KG_MM3_PER_G_CM3
        wpm = rho_o * A_o + rho_i * A_i
    except ValueError as e:
        problem = str(e)
    tau0 = float(st.tau[0])
    free = np.ones(elem.size, bool)
    if tau0 < 0:
        free[notch == 0] = False
    return Chain(pairs=p, k=k, starts=starts, lengths=lengths, is_elem=is_elem, elem=elem, notch=notch,
                 flex_o=flex_o, C_i=C_i, wpm=wpm, q=float(q), tau0=tau0, ko0=st.kappa_o[0][notch], free=free,
                 density_problem=problem)


def layout(ch: Chain, case: ld.LoadCase) -> ld.Layout:
    """The load case as points on the chain's pieces (tip loads at s = S). Raises ValueError for
    gravity on a tube without density or an arc length outside the robot."""
    S = ch.length
    s, F, M = [], [], []
    for i, p in enumerate(case.points):
        si = S if p.s is None else float(p.s)
        if not 0.0 <= si <= S * (1 + 1e-12):
            raise ValueError(f"load {i + 1}: arc length s = {si:.6g} mm is outside the robot: 0 ≤ s ≤ {S:.6g} mm")
        s.append(min(si, S))
        F.append(p.force)
        M.append(p.moment)
    if case.gravity is not None and any(case.gravity):
        if ch.wpm is None:
            raise ValueError(ch.density_problem)
        sg, Fg = ld.gravity_lumps(np.asarray(case.gravity, float), ch.starts, ch.lengths, ch.wpm)
        s += list(sg)
        F += list(Fg)
        M += [(0.0, 0.0, 0.0)] * sg.size
    s = np.array(s, float).reshape(-1)
    if not (np.all(np.isfinite(np.array(F, float))) and np.all(np.isfinite(np.array(M, float)))):
        raise ValueError("loads must be finite (forces in N, moments in N·mm, gravity in m/s²)")
    order = np.argsort(s, kind="stable")
    s = s[order]
    F = np.array(F, float).reshape(-1, 3)[order]
    M = np.array(M, float).reshape(-1, 3)[order]
    piece, frac = ld.attach(s, ch.starts, ch.lengths)
    return ld.Layout(piece=piece, frac=frac, s=s, F=F, M=M)


# --------------------------------------------------------------------------- geometry (complex-safe)


def _sinc(t):
    """sin t / t, analytic (complex-step safe) and without a division for |t| < 1e-3 (series to t⁴,
    truncation below 1e-22)."""
    small = np.abs(t) < 1e-3
    ts = np.where(small, 1.0, t)
    t2 = t * t
    return np.where(small, 1.0 - t2 / 6.0 + t2 * t2 / 120.0, np.sin(ts) / ts)


def _arc(a, l):
    """Local end displacement (u along x, w along z) of an arc of turning a and length l (eq 11):
    u = l (1 − cos a)/a = l (a/2) sinc²(a/2), w = l sin a / a = l sinc(a)."""
    half = _sinc(0.5 * a)
    return l * (0.5 * a) * half * half, l * _sinc(a)


def _rsum(v, idx):
    """Σ_{p ≥ idx} v[..., p] for every index in ``idx`` (sums over the loads distal to a point)."""
    c = v[..., ::-1].cumsum(axis=-1)[..., ::-1]  # the method: np.cumsum's dispatch costs more here
    return np.concatenate([c, np.zeros(c.shape[:-1] + (1,), c.dtype)], axis=-1)[..., idx]


@dataclass(frozen=True)
class Placed:
    """A layout prepared for the residual: ``idx`` (Np,) the first load distal to every piece's
    middle (loads sorted by s), ``SF`` (2, Np) the distal Σ Fx and Σ Fz there (dead loads: fixed);
    ``idx_e``, ``SF_e`` those at the elements; ``piece``, ``frac`` (P + E,) the piece of every load
    and element midpoint and how far along it they lie."""

    lay: ld.Layout
    idx: np.ndarray
    SF: np.ndarray
    idx_e: np.ndarray
    SF_e: np.ndarray
    piece: np.ndarray
    frac: np.ndarray


def place(ch: Chain, lay: ld.Layout) -> Placed:
    idx = np.searchsorted(lay.s, ch.starts + 0.5 * ch.lengths, side="right")
    SF = np.stack([_rsum(lay.F[:, 0], idx), _rsum(lay.F[:, 2], idx)])
    return Placed(lay=lay, idx=idx, SF=SF, idx_e=idx[ch.elem], SF_e=SF[:, ch.elem],
                  piece=np.concatenate([lay.piece, ch.elem]), frac=np.concatenate([lay.frac, np.full(ch.E, 0.5)]))


@dataclass(frozen=True)
class Geometry:
    """Deformed chain for a batch B: piece start x, z, θ (B, Np + 1, the last entry is the tip),
    load positions and headings (B, P), element midpoints (B, E), axial force N at piece middles and
    the outer tube's change of axial strain ``deps`` there."""

    x: np.ndarray
    z: np.ndarray
    th: np.ndarray
    xp: np.ndarray
    zp: np.ndarray
    thp: np.ndarray
    xm: np.ndarray
    zm: np.ndarray
    N: np.ndarray
    kappa: np.ndarray
    deps: np.ndarray


def geometry(ch: Chain, ko, dtau, pl: Placed, F=None) -> Geometry:
    """The deformed chain for κ_o (B, E) and Δτ (B,); ``F`` (B, P, 3) overrides the layout's forces."""
    lay, pe = pl.lay, ch.per_element
    B = ko.shape[0]
    g_o = pe.gamma_o
    kap = ko / (1.0 + g_o * ko)  # eq 9
    h_e = pe.h_e
    l0 = h_e / (1.0 - g_o * kap)  # eq 10
    dt = np.result_type(ko, dtau, lay.F if F is None else F)
    turn = np.zeros((B, ch.lengths.size), dt)
    turn[:, ch.elem] = kap * l0
    th = np.zeros((B, ch.lengths.size + 1), dt)
    turn.cumsum(axis=-1, out=th[:, 1:])
    # the axial force at every piece's middle needs only the headings (turning ignores stretch)
    th_mid = th[:, :-1] + 0.5 * turn
    if F is None:
        SFx, SFz = pl.SF
    else:
        SFx, SFz = _rsum(F[..., 0], pl.idx), _rsum(F[..., 2], pl.idx)
    N = SFx * np.sin(th_mid) + SFz * np.cos(th_mid)
    deps = (N - dtau[:, None]) * ch.flex_o
    length = ch.lengths * (1.0 + deps)
    length[:, ch.elem] = l0 + h_e * deps[:, ch.elem]
    # pieces, then loads and element midpoints (points at ``frac`` along their pieces), in one pass
    piece, frac = pl.piece, pl.frac
    a = turn[:, piece] * frac
    Np = ch.lengths.size
    u, w = _arc(np.concatenate([turn, a], axis=-1), np.concatenate([length, length[:, piece] * frac], axis=-1))
    c, s = np.cos(th[:, :-1]), np.sin(th[:, :-1])
    x = np.zeros_like(th)
    z = np.zeros_like(th)
    (c * u[:, :Np] + s * w[:, :Np]).cumsum(axis=-1, out=x[:, 1:])
    (-s * u[:, :Np] + c * w[:, :Np]).cumsum(axis=-1, out=z[:, 1:])
    u, w = u[:, Np:], w[:, Np:]
    c, s = c[:, piece], s[:, piece]
    xq, zq = x[:, piece] + c * u + s * w, z[:, piece] - s * u + c * w
    P = lay.piece.size
    return Geometry(x=x, z=z, th=th, xp=xq[:, :P], zp=zq[:, :P], thp=th[:, piece[:P]] + a[:, :P], xm=xq[:, P:],
                    zm=zq[:, P:], N=N, kappa=kap, deps=deps)


def residual(ch: Chain, X, pl: Placed, F=None, M=None, geo: Geometry | None = None):
    """Scaled residuals (B, E_free + 1) for unknowns X (B, E_free + 1) = [κ_o of free elements, Δτ].

    Rows: moment balance / (E_o I_o + E_i I_i) (1/mm), then the length constraint (mm). ``F``/``M``
    (B, P, 3) override the layout's loads (derivatives with respect to a load); ``geo``: the
    :func:`geometry` of these X and F when the caller has it already.
    """
    lay, pe = pl.lay, ch.per_element
    X = np.atleast_2d(X)
    B = X.shape[0]
    ko = np.zeros((B, ch.E), X.dtype)
    ko[:, ch.free] = X[:, :-1]
    dtau = X[:, -1]
    if geo is None:
        geo = geometry(ch, ko, dtau, pl, F)
    Fl = lay.F if F is None else F
    Ml = lay.M if M is None else M
    Fx, Fz = pl.SF_e if F is None else (_rsum(Fl[..., 0], pl.idx_e), _rsum(Fl[..., 2], pl.idx_e))
    Q = _rsum(geo.zp * Fl[..., 0] - geo.xp * Fl[..., 2] + Ml[..., 1], pl.idx_e)
    m_ext = Q - geo.zm * Fx + geo.xm * Fz  # Σ distal (r_p − r_mid) × F + M, y component
    EIo, EIi, d, g_o = pe.EI_o, pe.EI_i, pe.d, pe.gamma_o
    bal = EIo * ko + EIi * ko / (1.0 - d * ko) - (ch.tau0 + dtau[:, None]) * d - geo.N[:, ch.elem] * g_o - m_ext
    if pe.EI_t is not None:
        bal = bal + pe.EI_t * geo.kappa  # EI_t (E,), or (B, E): a joint set per row (robot_batch)
    bal = bal / pe.EI_sum
    con = (pe.d_h * (ko - ch.ko0)).sum(axis=-1) + dtau * ch.C_i - (ch.lengths * geo.deps).sum(axis=-1)
    return np.concatenate([bal[:, ch.free], con[:, None]], axis=-1)


def jacobian(f, x: np.ndarray) -> np.ndarray:
    """∂f/∂x (M, N) by the complex step, every column in one batched call of f ((B, N) → (B, M))."""
    n = x.size
    X = x[None, :] + 1j * _H * np.eye(n)
    return np.imag(f(X)).T / _H


# --------------------------------------------------------------------------- the solve


@dataclass(frozen=True)
class Loaded:
    """A loaded equilibrium of one segment (base frame, mm, N, rad).

    ``kappa_o``/``kappa`` (E,) per element; ``tau`` N; ``tip`` (x, z, θ); ``points`` (Np + 1, 3)
    x, z, θ at every piece start and the tip; ``strain`` (n,) peak edge strain per notch (eqs 16–17
    at the element curvatures and at the notch ends); ``reaction`` (6,) the force (N) and moment (N·mm, about the base
    origin) the base exerts on the robot; ``fraction`` the share of the load it carries (1.0 unless
    continuation stopped).
    """

    chain: Chain
    x: np.ndarray
    kappa_o: np.ndarray
    kappa: np.ndarray
    tau: float
    tip: tuple[float, float, float]
    points: np.ndarray
    strain: np.ndarray
    reaction: np.ndarray
    N: np.ndarray  # (E,) axial resultant of the distal loads at each element's midpoint, N (tension > 0)
    fraction: float = 1.0


def edge_strain(ch: Chain, ko: np.ndarray) -> np.ndarray:
    """(B, n) peak in-plane edge strain per notch (eqs 16–17) for element curvatures κ_o (B, E).

    Taken at every element's midpoint and at both ends of every notch, where the curvature is
    extrapolated linearly from the two nearest midpoints (a tip force's moment peaks at the notch's
    proximal end: the midpoints alone would err by O(1/k)).
    """
    p = ch.pairs
    B = ko.shape[0]
    kk = ko.reshape(B, p.n, ch.k)
    if ch.k > 1:
        kk = np.concatenate([1.5 * kk[..., :1] - 0.5 * kk[..., 1:2], kk, 1.5 * kk[..., -1:] - 0.5 * kk[..., -2:-1]],
                            axis=-1)
    kk = np.where(ch.free.reshape(p.n, ch.k)[:, :1], kk, 0.0)
    d = p.d[:, None]
    ki = kk / (1.0 - d * kk)
    return np.max([np.abs(kk) * p.e_back_o[:, None], np.abs(kk) * p.e_cut_o[:, None],
                   np.abs(ki) * p.e_back_i[:, None], np.abs(ki) * p.e_cut_i[:, None]], axis=(0, 3))


def states(chs, geo: Geometry, F: np.ndarray, M: np.ndarray, x: np.ndarray, fraction: float = 1.0) -> list[Loaded]:
    """The :class:`Loaded` of each of B rows: row b on chain ``chs[b]`` (the rows' chains differ in
    their unloaded state only) at unknowns x[b] (B, N), its deformed ``geo`` (B rows,
    :func:`geometry`) and the loads F, M (B, P, 3) (N, N·mm) in the chain's frame."""
    ch = chs[0]
    ko = np.zeros((x.shape[0], ch.E))
    ko[:, ch.free] = x[:, :-1]
    strain = edge_strain(ch, ko)
    pts = np.stack([geo.x, geo.z, geo.th], axis=-1)
    r = np.stack([geo.xp, np.zeros_like(geo.xp), geo.zp], axis=-1)
    reaction = -np.concatenate([F.sum(axis=1), (np.cross(r, F) + M).sum(axis=1)], axis=-1)
    return [Loaded(chain=chs[b], x=x[b], kappa_o=ko[b], kappa=geo.kappa[b], tau=chs[b].tau0 + float(x[b, -1]),
                   tip=tuple(float(v) for v in pts[b, -1]), points=pts[b], strain=strain[b], reaction=reaction[b],
                   N=geo.N[b, ch.elem], fraction=fraction) for b in range(x.shape[0])]


def _state(ch: Chain, lay: ld.Layout, x: np.ndarray, fraction: float) -> Loaded:
    ko = np.zeros(ch.E)
    ko[ch.free] = x[:-1]
    geo = geometry(ch, ko[None], x[-1:], place(ch, lay))
    return states([ch], geo, lay.F[None], lay.M[None], np.asarray(x)[None], fraction)[0]


def unloaded_x(ch: Chain) -> np.ndarray:
    """The unknowns of the unloaded state: today's κ_o (eq 7) and Δτ = 0."""
    return np.concatenate([ch.ko0[ch.free], [0.0]])


def _root(ch, lay, x0, tol):
    """Solve from ``x0`` for the change y = x − x0: MINPACK's hybr bounds its first step by 100 ×
    |D x0| (D its scaling), so from a nearly straight unloaded state (x0 ≈ 0, tiny q) it would crawl;
    with y₀ = 0 the bound is 100 in D's units."""
    from scipy.optimize import root

    lay = place(ch, lay)

    def fun(y):
        return residual(ch, (x0 + y)[None], lay)[0]

    def jac(y):
        return jacobian(lambda X: residual(ch, X, lay), x0 + y)

    with np.errstate(all="ignore"):
        res = root(fun, np.zeros_like(x0), jac=jac, method="hybr", options={"xtol": 1e-14})
        x = x0 + res.x
        ok = bool(np.all(np.isfinite(x))) and float(np.max(np.abs(fun(res.x)))) <= tol
    return x, ok


def solve(ch: Chain, case: ld.LoadCase, tol: float = 1e-11, min_step: float = 1e-3,
          start: Loaded | None = None) -> Loaded:
    """The equilibrium under ``case`` (module docstring). Zero load returns the unloaded state.

    Tries the full load from the unloaded state, then load continuation (steps halved on failure,
    grown by 1.5 on success). Raises :class:`EquilibriumLost` carrying the last converged state
    when a step below ``min_step`` of the load fails; ValueError for a bad load case. ``start``: a
    converged state of the same chain under a nearby load, tried first as the starting point.
    ``tol`` bounds the scaled residual (1/mm for the balances, mm for the constraint).
    """
    lay = layout(ch, case)
    x = unloaded_x(ch)
    if case.is_zero:
        return _state(ch, lay, x, 1.0)
    if start is not None and start.chain is ch:  # a nearby converged state (a load path)
        xs, ok = _root(ch, lay, start.x, tol)
        if ok:
            return _state(ch, lay, xs, 1.0)
    xs, ok = _root(ch, lay, x, tol)
    if ok:
        return _state(ch, lay, xs, 1.0)
    done, step, last = 0.0, 0.25, None
    while done < 1.0:
        target = min(1.0, done + step)
        lay_t = dataclasses.replace(lay, F=lay.F * target, M=lay.M * target)
        xs, ok = _root(ch, lay_t, x, tol)
        if ok:
            x, done, last = xs, target, _state(ch, lay_t, xs, target)
            step *= 1.5
        else:
            step /= 2
            if step < min_step:
                raise EquilibriumLost(done, last)
    return _state(ch, lay, x, 1.0)

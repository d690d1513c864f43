"""CPPR notch mechanics and forward kinematics (paper Section II, eqs 2–13, 16–17).

Frame: tube axis z, bending in the x–z plane, κ > 0 bends toward +x. Pulling the inner tube
(q > 0) puts tension τ > 0 in it. Signed neutral-axis offsets γ = γ̄ cos φ (eq 1); a notch with
φ_o = π has ``sign`` +1 (γ_o = −γ̄_o, γ_i = +γ̄_i) and bends toward +x under pull.

Everything is vectorised: arrays over notches (n,) and over actuation values (m,), giving (m, n)
states. Units: mm, N, N/mm².
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from cppr_fab.model.roots import bracket_roots, find_roots
from cppr_fab.model.sections import notch_section
from cppr_fab.model.values import Design


@dataclass(frozen=True)
class NotchPairs:
    """Per-notch constants of a notch table, each an (n,) array (mm, N/mm², N·mm²)."""

    h: np.ndarray
    c: float
    sign: np.ndarray  # +1: φ_o = π (bends toward +x under pull), −1: φ_o = 0
    gbar_o: np.ndarray  # γ̄ of the outer / inner notch section, mm
    gbar_i: np.ndarray
    gamma_o: np.ndarray  # signed offsets (eq 1)
    gamma_i: np.ndarray
    d: np.ndarray  # γ_i − γ_o (eq 3)
    EI_o: np.ndarray
    EI_i: np.ndarray
    e_back_o: np.ndarray  # centroid → backbone-side fibre (eq 16 distance), mm
    e_cut_o: np.ndarray  # centroid → cut-face fibre (eq 17 distance), mm
    e_back_i: np.ndarray
    e_cut_i: np.ndarray
    area_o: np.ndarray
    area_i: np.ndarray
    I_o: np.ndarray
    I_i: np.ndarray
    Imin_o: np.ndarray
    Imin_i: np.ndarray
    E_o: float
    E_i: float
    #: (n,) bending stiffness of later segments' transmission tubes running through each notch,
    #: N·mm² (multisegment.md, coupling); they bend at the centreline curvature κ. None: none.
    EI_t: np.ndarray | None = None

    @property
    def n(self) -> int:
        return len(self.h)


def notch_pairs(design: Design) -> NotchPairs:
    """Section properties and signed offsets of every notch pair of a notch-table design."""
    nt = design.notches
    if nt is None:
        raise ValueError("notch_pairs needs a design with a notch table (resolve targets first)")
    g_o = np.array([r.g_outer for r in nt.rows], dtype=float)
    g_i = np.array([r.g_inner for r in nt.rows], dtype=float)
    sign = np.array([r.sign for r in nt.rows], dtype=float)
    so = notch_section(design.outer.section, design.cut, g_o)
    si = notch_section(design.inner.section, design.cut, g_i)
    return pairs_from_sections(
        h=np.array([r.h for r in nt.rows], dtype=float), c=nt.c, sign=sign, so=so, si=si,
        E_o=design.outer.E, E_i=design.inner.E,
    )


def pairs_from_sections(*, h, c, sign, so, si, E_o: float, E_i: float) -> NotchPairs:
    """Build :class:`NotchPairs` from the two tubes' SectionProps (eqs 1–3)."""
    go, gi = np.asarray(so.gamma, float), np.asarray(si.gamma, float)
    gamma_o, gamma_i = -sign * go, sign * gi
    return NotchPairs(
        h=np.asarray(h, float), c=float(c), sign=np.asarray(sign, float),
        gbar_o=go, gbar_i=gi, gamma_o=gamma_o, gamma_i=gamma_i, d=gamma_i - gamma_o,
        EI_o=E_o * np.asarray(so.I, float), EI_i=E_i * np.asarray(si.I, float),
        e_back_o=np.asarray(so.e_backbone, float), e_cut_o=np.asarray(so.e_cut, float),
        e_back_i=np.asarray(si.e_backbone, float), e_cut_i=np.asarray(si.e_cut, float),
        area_o=np.asarray(so.area, float), area_i=np.asarray(si.area, float),
        I_o=np.asarray(so.I, float), I_i=np.asarray(si.I, float),
        Imin_o=np.asarray(so.I_min, float), Imin_i=np.asarray(si.I_min, float),
        E_o=float(E_o), E_i=float(E_i),
    )


# --------------------------------------------------------------------------- notch relations


def tension_from_kappa_o(p: NotchPairs, kappa_o) -> np.ndarray:
    """τ that holds outer-tube curvature κ_o at each notch (eq 7, plus Σ_t EI_t κ when coupled), N."""
    k = np.asarray(kappa_o, float)
    m = p.EI_o * k + p.EI_i * k / (1.0 - p.d * k)
    if p.EI_t is not None:
        m = m + p.EI_t * k / (1.0 + p.gamma_o * k)
    return m / p.d


def kappa_o_from_tension(p: NotchPairs, tau) -> np.ndarray:
    """Outer-tube curvature κ_o at each notch under tension τ (eq 7 solved exactly), 1/mm.

    Eq 7 is the quadratic a d κ² − (a + b + τ d²) κ + τ d = 0 (a = E_o I_o, b = E_i I_i); the
    physical root is the one through κ = 0 at τ = 0, written without cancellation. ``tau`` of
    shape (m,) gives (m, n).
    """
    t = np.asarray(tau, float)[..., None]
    a, b, d = p.EI_o, p.EI_i, p.d
    if p.EI_t is not None:
        a = a + p.EI_t  # start: the transmission bent at κ_o instead of κ, polished below
    x = t * d * d
    disc = np.where(x >= 0, (a + b - x) ** 2 + 4 * b * x, (a + b + x) ** 2 - 4 * a * x)
    k = 2 * t * d / ((a + b + x) + np.sqrt(disc))
    if p.EI_t is not None:
        # coupled eq 7: E_o I_o κ_o + E_i I_i κ_i + EI_t κ = τ d with κ = κ_o / (1 + γ_o κ_o) (eq 9).
        # The start is off by a relative O(share · γ_o κ) ≈ 1e-3; Newton on this monotone residual
        # squares that each step, so three reach round-off (tests/test_robot.py checks the balance).
        a0, g, et, td = p.EI_o, p.gamma_o, p.EI_t, t * d
        for _ in range(3):
            bu = b / (1.0 - d * k)
            tv = et / (1.0 + g * k)
            k = k - (k * (a0 + bu + tv) - td) / (a0 + bu * bu / b + tv * tv / et)
    return k


def dkappa_o_dtension(p: NotchPairs, kappa_o) -> np.ndarray:
    """∂κ_o/∂τ from differentiating eq 7 (coupled when ``p.EI_t`` is set), mm⁻¹ N⁻¹."""
    den = p.EI_o + p.EI_i / (1.0 - p.d * kappa_o) ** 2
    if p.EI_t is not None:
        den = den + p.EI_t / (1.0 + p.gamma_o * kappa_o) ** 2
    return p.d / den


def centreline_kappa(p: NotchPairs, kappa_o) -> np.ndarray:
    """κ = κ_o / (1 + γ_o κ_o) (eq 9), 1/mm."""
    return kappa_o / (1.0 + p.gamma_o * kappa_o)


def inner_kappa(p: NotchPairs, kappa_o) -> np.ndarray:
    """κ_i = κ_o / (1 − d κ_o) (from eqs 3–4), 1/mm."""
    return kappa_o / (1.0 - p.d * kappa_o)


def kappa_o_from_centreline(p: NotchPairs, kappa) -> np.ndarray:
    """κ_o = κ / (1 − γ_o κ) (eq 4), 1/mm."""
    return kappa / (1.0 - p.gamma_o * kappa)


# --------------------------------------------------------------------------- states


@dataclass(frozen=True)
class State:
    """Equilibria for m actuation values: tension (m,) and per-notch (m, n) quantities."""

    q: np.ndarray  # mm, eq 8 evaluated at the solution
    tau: np.ndarray  # N
    kappa_o: np.ndarray
    kappa_i: np.ndarray
    kappa: np.ndarray  # centreline, 1/mm
    l: np.ndarray  # centreline length over each notch (eq 10), mm


def _active(p: NotchPairs, tau: np.ndarray) -> np.ndarray:
    """(m, n) mask of notches free to bend: notch 1 is blocked when pushing (τ < 0), Sec. II-E."""
    act = np.ones((tau.size, p.n), dtype=bool)
    act[:, 0] = tau >= 0
    return act


def state_from_tension(p: NotchPairs, tau) -> State:
    """The equilibrium under inner-tube tension τ (N, shape (m,)); eq 7 at every notch."""
    tau = np.atleast_1d(np.asarray(tau, float))
    return _state(p, tau, np.where(_active(p, tau), kappa_o_from_tension(p, tau), 0.0))


def _state(p: NotchPairs, tau: np.ndarray, ko: np.ndarray) -> State:
    """The State of tensions τ (m,) N and their outer-tube curvatures κ_o (m, n) 1/mm (eqs 4, 8–10)."""
    k = centreline_kappa(p, ko)
    q = np.sum(p.d * p.h * ko, axis=-1)
    return State(q=q, tau=tau, kappa_o=ko, kappa_i=inner_kappa(p, ko), kappa=k, l=p.h / (1.0 - p.gamma_o * k))


def q_of_tension(p: NotchPairs, tau) -> tuple[np.ndarray, np.ndarray]:
    """q(τ) (eq 8 with eq 7 at every notch) and dq/dτ, for τ of shape (m,)."""
    tau = np.atleast_1d(np.asarray(tau, float))
    act = _active(p, tau)
    ko = np.where(act, kappa_o_from_tension(p, tau), 0.0)
    dk = np.where(act, dkappa_o_dtension(p, ko), 0.0)
    w = p.d * p.h
    return ko @ w, dk @ w


def _tension_bracket(p: NotchPairs, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A bracket [lo, hi] on τ (N) holding the root of q(τ) = q for each q (m,), from eq 7.

    With x = d κ_o and ρ = γ_o / d ∈ (−1, 0], eq 7 (coupled: plus EI_t κ, κ = κ_o / (1 + γ_o κ_o))
    reads τ d² = a x + b x / (1 − x) + e x / (1 + ρ x), increasing in x. Pulling to q ≥ 0, τ_hi gives
    every notch x ≥ r = q / Σh, so q(τ_hi) ≥ q: 1 + ρx ≥ 1 − x bounds the last term by e x / (1 − x).
    Pushing, τ_lo gives every free notch (2…n) x ≤ r = q / Σ_{j≥2} h: there 1 + ρx ≥ 1, so the last
    term is at least e x. q = 0 gives [0, 0], the root itself. A uniform uncoupled pattern meets the
    bounds exactly, so they are widened by 1e-9 relative to stay clear of round-off.
    """
    a, b, d2 = p.EI_o, p.EI_i, p.d * p.d
    e = 0.0 if p.EI_t is None else np.broadcast_to(p.EI_t, (q.size, p.n))
    pull = q >= 0
    free_push = float(np.sum(p.h[1:])) or 1.0  # one notch: never pushed (solve_q refuses it)
    r = np.where(pull, q / np.sum(p.h), q / free_push)[:, None]
    hi = np.max((a * r + (b + e) * r / (1 - r)) / d2, axis=-1) * (1 + 1e-9)
    lo = np.min(((a + e) * r + b * r / (1 - r)) / d2, axis=-1) * (1 + 1e-9)
    return np.where(pull, 0.0, lo), np.where(pull, hi, 0.0)


def solve_q(p: NotchPairs, q) -> State:
    """Forward kinematics: the equilibrium at relative base displacement q (mm, shape (m,)).

    Eq 8 fixes Σ d_j h_j κ_oj = q and eq 7 ties every notch's κ_oj to the one tension τ: n + 1
    equations, solved by Newton's method on all of them at once for all q (:func:`_joint_newton`),
    vectorised with the sets last; each step costs one pass of eq 7 over the notches (a Newton
    step on τ alone would solve eq 7 for every notch at every step). Eq 7 is convex in x = d κ_o
    (see :func:`_tension_bracket`), the steps start from the linear solution and converge
    quadratically to round-off; a set whose steps did not converge on the physical branch is
    solved again in the closed-form bracket by ``find_root`` on q(τ) − q (eq 7 solved exactly per
    notch). For q < 0 notch 1 is held straight (the first-notch rule).
    Raises ValueError for q the model cannot reach (pulling beyond Σ h, or pushing a one-notch segment).
    """
    q = np.atleast_1d(np.asarray(q, float))
    q_sup = float(np.sum(p.h))  # d κ_o → 1 as τ → ∞, so q < Σ h
    if np.any(q >= q_sup):
        raise ValueError(f"q = {q.max():.6g} mm is beyond the pull limit Σh = {q_sup:.6g} mm")
    if p.n == 1 and np.any(q < 0):
        raise ValueError("a one-notch segment cannot be pushed: notch 1 is blocked for q < 0")
    tau, ko, ok = _joint_newton(p, q)
    bad = ~ok
    if bad.any():
        lo, hi = _tension_bracket(p, q)
        per_q = p.EI_t is not None and np.ndim(p.EI_t) == 2  # transmission stiffness (m, n), one row per q

        def at(row):  # the pairs of these q (find_root passes a subset)
            return dataclasses.replace(p, EI_t=p.EI_t[row.astype(int)]) if per_q else p

        def excess(tau, q, row):
            return q_of_tension(at(row), tau)[0] - q

        rows = np.flatnonzero(bad).astype(float)
        tau[bad] = find_roots(excess, lo[bad], hi[bad], args=(q[bad], rows))
        ko[bad] = state_from_tension(at(rows), tau[bad]).kappa_o
    return _state(p, tau, ko)


def _joint_newton(p: NotchPairs, q: np.ndarray, maxiter: int = 40) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(τ (m,) N, κ_o (m, n) 1/mm, converged (m,)) of eqs 7–8 by Newton's method on (κ_o, τ).

    In x_j = d_j κ_oj, eq 7 times d_j reads τ d_j² = G_j(x_j), G(x) = x (a + b/(1 − x) + e/(1 + ρx))
    (a = E_oI_o, b = E_iI_i, e = EI_t, ρ = γ_o/d; :func:`_tension_bracket`), and eq 8 Σ h_j x_j = q.
    Linearising each G_j at x_j gives x_j′ = x_j − G_j/G_j′ + τ′ d_j²/G_j′, and eq 8 then fixes
    τ′ = (q − Σ h_j (x_j − G_j/G_j′)) / Σ h_j d_j²/G_j′ (d_1 taken as 0 for a blocked notch 1, whose x
    stays 0). From x = 0 the first step is the linear solution. The steps end when no x moved by
    more than 1e-9: the error is then of order that step squared (below 1e-16). On the physical
    branch each G_j increases with x, so eqs 7–8 have one root there and a converged step is it
    (this takes the place of the bracket check). Not converged: an x off that branch (x ≥ 1 or
    1 + ρx ≤ 0), a value not finite, or ``maxiter`` reached."""
    m, n = q.size, p.n
    col = (lambda v: np.asarray(v, float)[:, None])
    a, b, d = col(p.EI_o), col(p.EI_i), col(p.d)
    rho = col(p.gamma_o) / d
    e = None if p.EI_t is None else np.ascontiguousarray(np.broadcast_to(p.EI_t, (m, n)).T)
    d2 = np.repeat(d * d, m, axis=1)
    d2[0, q < 0] = 0.0  # notch 1 is blocked when pushing (Sec. II-E)
    h = np.asarray(p.h, float)
    r = d2 / (a + b + (0.0 if e is None else e))  # the first step, from x = 0
    tau = q / (h @ r)
    x = tau * r
    converged, step = False, np.full(m, np.inf)
    for _ in range(maxiter):
        u = 1.0 / (1.0 - x)
        bu = b * u
        stiff, slope = a + bu, a + bu * u
        if e is not None:
            v = 1.0 / (1.0 + rho * x)
            ev = e * v
            stiff += ev
            slope += ev * v
        r = d2 / slope
        s = x - x * stiff / slope  # x − G/G′ (G = x · stiff)
        tau = (q - h @ s) / (h @ r)
        x_new = s + tau * r
        step = np.abs(x_new - x).max(axis=0)
        x = x_new
        if not step.max() > 1e-9:  # NaN ends too, and is refused below
            converged = True
            break
    # the physical branch: both tubes' curvatures finite (1 − d κ_o > 0, eq 3; 1 + γ_o κ_o > 0, eq 9)
    ok = np.isfinite(tau) & np.all((x < 1.0) & (rho * x > -1.0), axis=0) & (converged | (step <= 1e-9))
    return tau, np.ascontiguousarray((x / d).T), ok


def tension_at_strain(p: NotchPairs, eps: float, direction: int) -> float:
    """Tension τ (N) at which the peak edge strain reaches ``eps``; direction +1 pull, −1 push.

    The peak strain grows with |τ| on either side of 0; the bracket is grown on the asked side only.
    """
    scale = 1.0 / float(np.max(np.abs(p.d) / (p.EI_o + p.EI_i) * np.maximum(p.e_back_o, p.e_cut_o)))

    def excess(tau):
        return peak_strain(p, state_from_tension(p, tau)) - eps

    guess = direction * eps * scale
    if direction > 0:
        lo, hi = bracket_roots(excess, np.array([0.0]), np.array([guess]), xmin=0.0)
    else:
        lo, hi = bracket_roots(excess, np.array([guess]), np.array([0.0]), xmax=0.0)
    return float(find_roots(excess, lo, hi)[0])


# --------------------------------------------------------------------------- strain (eqs 16–17)


def edge_strains(p: NotchPairs, state: State) -> np.ndarray:
    """Edge strain magnitudes (m, n, 4): [a_outer, b_outer, a_inner, b_inner] (eqs 16–17).

    Uses the exact tube curvatures κ_o, κ_i (eq 4) and the sections' real extreme fibres.
    """
    ko, ki = np.abs(state.kappa_o), np.abs(state.kappa_i)
    return np.stack([ko * p.e_back_o, ko * p.e_cut_o, ki * p.e_back_i, ki * p.e_cut_i], axis=-1)


def peak_strain(p: NotchPairs, state: State) -> np.ndarray:
    """Largest edge strain over all notches and edges, per state (m,) (:func:`edge_strains`)."""
    ko, ki = np.abs(state.kappa_o), np.abs(state.kappa_i)
    return np.maximum(ko * np.maximum(p.e_back_o, p.e_cut_o), ki * np.maximum(p.e_back_i, p.e_cut_i)).max(axis=-1)


# --------------------------------------------------------------------------- shape (eqs 11–13)


@dataclass(frozen=True)
class Shape:
    """Planar poses (m, n + 1): every notch base, then the tip. x, z in mm, θ heading in rad.

    The origin is the base of notch 1 with heading +z. The tip includes ``tip_length``.
    """

    x: np.ndarray
    z: np.ndarray
    theta: np.ndarray

    def frames(self) -> np.ndarray:
        """Homogeneous 4×4 transforms (m, n + 1, 4, 4): rotation about y by θ, then position."""
        c, s = np.cos(self.theta), np.sin(self.theta)
        T = np.zeros(self.x.shape + (4, 4))
        T[..., 0, 0], T[..., 0, 2], T[..., 2, 0], T[..., 2, 2] = c, s, -s, c
        T[..., 1, 1] = T[..., 3, 3] = 1.0
        T[..., 0, 3], T[..., 2, 3] = self.x, self.z
        return T


def _bend(kappa: np.ndarray, l: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Local displacement (u along x, w along z) and turning of a constant-curvature bend (eq 11)."""
    a = np.asarray(np.multiply(kappa, l), float)
    l = np.broadcast_to(np.asarray(l, float), a.shape)
    small = np.abs(a) < 1e-6
    a_safe = np.where(small, 1.0, a)
    u, w = np.empty(a.shape), np.empty(a.shape)
    np.divide(l * (1 - np.cos(a_safe)), a_safe, out=u)
    np.divide(l * np.sin(a_safe), a_safe, out=w)
    if small.any():  # the series where the closed form loses its digits (straight notches, e.g. notch 1 pushed)
        a_s, l_s = a[small], l[small]
        u[small] = l_s * (a_s / 2 - a_s**3 / 24)
        w[small] = l_s * (1 - a_s**2 / 6)
    return u, w, a


def shape(p: NotchPairs, state: State, tip_length: float = 0.0) -> Shape:
    """Poses of every notch base and the tip (eq 13: Π T_bend,j T_rigid,j), vectorised over m.

    Each notch turns the heading by κ_j l_j, so the headings are the running sums of the turns; each
    bend and rigid section then moves the position by its local (u, w) (eq 11) and its reach turned
    by the heading there, and the positions are the running sums of those moves."""
    u, w, turn = _bend(state.kappa, state.l)
    m, n = state.kappa.shape
    th = np.zeros((m, n + 1))
    np.cumsum(turn, axis=1, out=th[:, 1:])
    # cos θ + i sin θ of each heading itself: a running product of the turns' would carry its
    # round-off along the notches (a calibration's finite differences then see it)
    heading = np.cos(th) + 1j * np.sin(th)
    reach = np.full(n, p.c)
    reach[-1] += tip_length
    # z + i x: each bend's (w, u) and the next rigid reach along z, turned by the heading there
    zx = np.zeros((m, n + 1), complex)
    np.cumsum(heading[:, :-1] * (w + 1j * u) + reach * heading[:, 1:], axis=1, out=zx[:, 1:])
    return Shape(x=np.ascontiguousarray(zx.imag), z=np.ascontiguousarray(zx.real), theta=th)

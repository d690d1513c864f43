"""Load capacity of a segment along a load direction (docs/loads.md, "Capacity").

For a tip wrench f·u (u a direction: force components N, moment components N·mm per unit of f),
the capacity is the largest f ≥ 0 before the first of

* ``strain_design``: the peak strain (in-plane edges, eqs 16–17, plus the out-of-plane bending
  strain, plus the larger axial strain |τ − N|/(E_o A_o), |τ|/(E_i A_i)) reaches ε_FS — a warning limit;
* ``strain_max``: it reaches the smaller ε_max of the two tubes' materials — failure;
* ``buckling``: the compressed tube's axial force in a notch reaches Euler's π² E I_min / h²
  (the paper's h_cr = π √(E I_min / P), Sec. VI, with the loaded forces: the outer tube carries
  τ − N, the inner τ) — failure;
* ``closure``: a notch opening closes, |κ_x| (γ̄_x + e_x) = 1 bending toward its cut side
  (:func:`checks.closure.closure_curvature`) — failure;
* ``equilibrium``: the loaded solve finds no static state (the last magnitude that converged is
  reported) — failure.

Each limit is a ratio (value / limit) of the response; the magnitude is marched geometrically from a
linear estimate until a failure ratio reaches 1, then every crossing in the last bracket is found
with ``scipy.optimize.brentq`` (relative tolerance 1e-5) or, for equilibrium, by bisection.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cppr_fab.checks.closure import closure_curvature
from cppr_fab.model import loads as ld
from cppr_fab.model import response as rsp
from cppr_fab.model import statics as stx

FAIL_LIMITS = ("strain_max", "buckling", "closure", "equilibrium")
LIMITS = ("strain_design",) + FAIL_LIMITS
F_CAP = 1e4  #: N (or N·mm per unit of a moment direction): the search stops here, reported as beyond


@dataclass(frozen=True)
class Capacity:
    """``limits``: magnitude (N along the direction) at which each limit is reached, None beyond
    :data:`F_CAP`; ``warn`` = the strain_design one, ``fail`` the smallest failure one and
    ``governing`` its name (None when none is reached)."""

    direction: tuple[float, ...]
    limits: dict
    warn: float | None
    fail: float | None
    governing: str | None


def ratios(design, ch: stx.Chain, r: rsp.Response) -> dict:
    """Value / limit of every limit but equilibrium for a response (module docstring)."""
    p, st = ch.pairs, r.state
    j = ch.notch
    eps_max = min(design.outer.material.strain_max, design.inner.material.strain_max)
    P_o = st.tau - st.N  # compression in the outer tube per element
    P_i = -st.tau * np.ones(ch.E)
    buck = max(float(np.max(P_o * p.h[j] ** 2 / (np.pi**2 * p.E_o * p.Imin_o[j]))),
               float(np.max(P_i * p.h[j] ** 2 / (np.pi**2 * p.E_i * p.Imin_i[j]))))
    ko = st.kappa_o
    ki = ko / (1.0 - p.d[j] * ko)
    toward = st.kappa * p.sign[j]
    e_o, e_i = design.outer.section.half_extent, design.inner.section.half_extent
    close = max(float(np.max(np.where(toward > 0, np.abs(ko) / closure_curvature(p.gbar_o[j], e_o), 0.0))),
                float(np.max(np.where(toward < 0, np.abs(ki) / closure_curvature(p.gbar_i[j], e_i), 0.0))))
    axial = max(float(np.max(np.abs(P_o) / (p.E_o * p.area_o[j]))), abs(st.tau) / float(np.min(p.E_i * p.area_i)))
    peak = float(np.max(r.strain)) + axial
    return {"strain_design": peak / design.strain_design, "strain_max": peak / eps_max, "buckling": buck,
            "closure": close}


def _wrench(u, f) -> ld.LoadCase:
    u = np.asarray(u, float) * f
    return ld.LoadCase(points=(ld.PointLoad(force=tuple(u[:3]), moment=tuple(u[3:])),))


def capacity(design, ch: stx.Chain, u, base: ld.LoadCase | None = None) -> Capacity:
    """Capacity along the tip wrench direction ``u`` (6,), with ``base`` (e.g. gravity) applied too."""
    u = np.asarray(u, float)
    base_pts = () if base is None else base.points
    grav = None if base is None else base.gravity

    path: dict = {}  # converged states by magnitude: the nearest smaller one starts the next solve

    def at(f):
        case = ld.LoadCase(points=base_pts + _wrench(u, f).points, gravity=grav)
        below = [g for g in path if g <= f]
        start = path[max(below)] if below else None
        try:
            r = rsp.respond(design, ch, case, start=start)
        except stx.EquilibriumLost:
            return None
        path[f] = r.state
        return ratios(design, ch, r)

    r0 = at(0.0)
    if r0 is None:
        return Capacity(tuple(u), {k: 0.0 for k in LIMITS}, 0.0, 0.0, "equilibrium")
    found = {k: 0.0 for k in r0 if r0[k] >= 1.0}
    probe = 1e-3
    r1 = at(probe)
    slope = max((r1[k] - r0[k]) / probe for k in r0) if r1 is not None else 0.0
    f = 0.5 * (1.0 - max(r0.values())) / slope if slope > 0 else 1.0
    f = min(max(f, 1e-6), F_CAP)
    lo, r_lo = 0.0, r0
    while True:
        r = at(f)
        if r is None:  # bisect on solvability between lo and f
            a, b = lo, f
            for _ in range(30):
                mid = 0.5 * (a + b)
                if at(mid) is None:
                    b = mid
                else:
                    a = mid
                if b - a <= 1e-6 * b:
                    break
            found.setdefault("equilibrium", a)
            hi = a
            r = at(a)
        else:
            hi = f
        for k in r:
            if k not in found and r[k] >= 1.0 and r_lo[k] < 1.0:
                found[k] = _crossing(at, k, lo, hi)
        if "equilibrium" in found or any(k in found for k in FAIL_LIMITS) or f >= F_CAP:
            break
        lo, r_lo, f = f, r, min(1.6 * f, F_CAP)
    limits = {k: found.get(k) for k in LIMITS}
    fails = {k: v for k, v in limits.items() if k in FAIL_LIMITS and v is not None}
    gov = min(fails, key=fails.get) if fails else None
    return Capacity(direction=tuple(float(v) for v in u), limits=limits, warn=limits["strain_design"],
                    fail=fails[gov] if gov else None, governing=gov)


def _crossing(at, key: str, lo: float, hi: float) -> float:
    from scipy.optimize import brentq

    def g(f):
        r = at(f)
        return math.inf if r is None else r[key] - 1.0

    if g(hi) <= 0:  # the crossing sits at hi up to round-off
        return hi
    return float(brentq(g, lo, hi, rtol=1e-5, xtol=1e-12))

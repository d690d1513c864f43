"""Load capacity of a segment along load directions (docs/loads.md, "Capacity").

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
* ``stability``: the path's equilibrium stops being stable — the pair buckles as a whole in plane
  (:mod:`checks.load_stability`; the last stable magnitude) — failure;
* ``equilibrium``: the loaded solve finds no static state (the last magnitude that converged is
  reported) — failure.

Each limit is a ratio (value / limit) of the response. The search runs every direction at once
(:mod:`model.load_path`): from a linear estimate (the tangent of the equilibrium at f = 0) it
marches each direction's magnitude by secant steps (at most doubling) until a failure ratio
reaches 1, then finds every crossing below the first failure by the Illinois variant of regula
falsi on the scalar magnitude, each solve started from the converged states around it. A crossing
is accepted when its ratio is within :data:`RTOL` of 1 (or its bracket is narrower than RTOL of the
load); equilibrium loss is bracketed by bisection to :data:`EQ_RTOL`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cppr_fab.checks.closure import closure_curvature
from cppr_fab.model import load_path as lp
from cppr_fab.model import loads as ld
from cppr_fab.model import response as rsp
from cppr_fab.model import statics as stx

RATIO_LIMITS = ("strain_design", "strain_max", "buckling", "closure")
FAIL_LIMITS = ("strain_max", "buckling", "closure", "stability", "equilibrium")
LIMITS = ("strain_design",) + FAIL_LIMITS
F_CAP = 1e4  #: N (or N·mm per unit of a moment direction): the search stops here, reported as beyond
RTOL = 1e-7  #: a crossing's ratio within this of 1, or its magnitude bracketed to this share
EQ_RTOL = 1e-4  #: the last converged magnitude before an equilibrium loss, bracketed to this share
_MAX_ROUNDS = 80
SHORT = 0.05  #: a failed step this short (share of the load) goes to the load continuation of statics.solve
SOFT = "soft"  #: a step that was too long to converge


@dataclass(frozen=True)
class Capacity:
    """``limits``: magnitude (N along the direction) at which each limit is reached, None when not
    reached before the governing failure (or beyond :data:`F_CAP`); ``warn`` = the strain_design
    one, ``fail`` the smallest failure one and ``governing`` its name (None when none is reached)."""

    direction: tuple[float, ...]
    limits: dict
    warn: float | None
    fail: float | None
    governing: str | None


def _fields(design, ch: stx.Chain, ko, kappa, tau, N, strain):
    """Per element (B, E): buckling and closure ratios; the axial strain (B,) and the peak bending
    strain per notch (B, n) — what :func:`ratios_batch` and :func:`notch_ratios` reduce."""
    p = ch.pairs
    j = ch.notch
    tau = np.asarray(tau, float)[:, None]
    P_o = tau - N  # compression in the outer tube per element
    P_i = -tau * np.ones_like(N)
    buck = np.maximum(P_o * p.h[j] ** 2 / (np.pi**2 * p.E_o * p.Imin_o[j]),
                      P_i * p.h[j] ** 2 / (np.pi**2 * p.E_i * p.Imin_i[j]))
    ki = ko / (1.0 - p.d[j] * ko)
    toward = kappa * p.sign[j]
    e_o, e_i = design.outer.section.half_extent, design.inner.section.half_extent
    close = np.maximum(np.where(toward > 0, np.abs(ko) / closure_curvature(p.gbar_o[j], e_o), 0.0),
                       np.where(toward < 0, np.abs(ki) / closure_curvature(p.gbar_i[j], e_i), 0.0))
    axial = np.maximum(np.max(np.abs(P_o) / (p.E_o * p.area_o[j]), axis=-1),
                       np.abs(tau[:, 0]) / float(np.min(p.E_i * p.area_i)))
    return buck, close, axial, np.asarray(strain, float)


def _strains(design, peak) -> dict:
    eps_max = min(design.outer.material.strain_max, design.inner.material.strain_max)
    return {"strain_design": peak / design.strain_design, "strain_max": peak / eps_max}


def ratios_batch(design, ch: stx.Chain, ko, kappa, tau, N, strain) -> dict:
    """Value / limit (B,) of every limit but equilibrium for B states: κ_o and κ (B, E), τ (B,) N,
    the distal axial force N (B, E) and the peak bending strain per notch (B, n)."""
    buck, close, axial, strain = _fields(design, ch, ko, kappa, tau, N, strain)
    peak = np.max(strain, axis=-1) + axial
    return {**_strains(design, peak), "buckling": np.max(buck, axis=-1), "closure": np.max(close, axis=-1)}


def notch_ratios(design, ch: stx.Chain, ko, kappa, tau, N, strain) -> dict:
    """The ratios of :func:`ratios_batch` per notch (B, n) before their largest is taken: each notch's
    peak strain plus the state's axial strain, its elements' largest buckling and closure ratio."""
    buck, close, axial, strain = _fields(design, ch, ko, kappa, tau, N, strain)
    per = {}
    for k, v in (("buckling", buck), ("closure", close)):
        out = np.full(strain.shape, -np.inf)
        np.maximum.at(out.T, ch.notch, v.T)
        per[k] = out
    return {**_strains(design, strain + axial[:, None]), **per}


def ratios(design, ch: stx.Chain, r: rsp.Response) -> dict:
    """Value / limit of every limit but equilibrium for one response (module docstring)."""
    st = r.state
    out = ratios_batch(design, ch, st.kappa_o[None], st.kappa[None], [st.tau], st.N[None], r.strain[None])
    return {k: float(v[0]) for k, v in out.items()}


def _evaluate(design, P: lp.Paths, idx, f, X, props=None) -> dict:
    """Ratios (b,) of paths ``idx`` at magnitudes f with states X (b, N)."""
    ch = P.ch
    ko = np.zeros((idx.size, ch.E))
    ko[:, ch.free] = X[:, :-1]
    dtau = X[:, -1]
    F, M = lp.wrench(P, idx, f)
    g = stx.geometry(ch, ko, dtau, P.pl, F)
    o = rsp.out_of_plane(design, ch, ko, dtau, P.pl.lay, F, M, props)
    return ratios_batch(design, ch, ko, g.kappa, ch.tau0 + dtau, g.N[:, ch.elem], stx.edge_strain(ch, ko) + o.strain)


class _Search:
    """Converged states along every path: ``pts[b]`` a list of (f, X, H, ratios) sorted by f."""

    def __init__(self, design, P: lp.Paths):
        self.design, self.P = design, P
        self.props = rsp.section_stiffness(design)
        B = P.U.shape[0]
        r0 = _evaluate(design, P, np.arange(B), np.zeros(B), np.broadcast_to(P.x0, (B, P.x0.size)), self.props)
        T = lp.tangent(P)
        self.T = T
        self.pts = [[(0.0, P.x0, P.H0, {k: float(v[b]) for k, v in r0.items()})] for b in range(B)]

    def predict(self, b: int, f: float):
        """A starting state for path b at f: the line through the two converged states nearest to f
        (the tangent at 0 with one), and the inverse Jacobian of the nearest."""
        pts = self.pts[b]
        fs = np.array([p[0] for p in pts])
        order = np.argsort(np.abs(fs - f))
        i = int(order[0])
        if len(pts) == 1:
            return pts[0][1] + f * self.T[b], pts[0][2]
        k = int(order[1])
        (f1, X1), (f2, X2) = (pts[i][0], pts[i][1]), (pts[k][0], pts[k][1])
        return X1 + (f - f1) / (f2 - f1) * (X2 - X1), pts[i][2]

    def solve(self, bs: list[int], fs: list[float], fallback: bool = True) -> list:
        """Ratios at (b, f) for every request, storing the states; :data:`SOFT` when a step longer
        than :data:`SHORT` of f from every converged state did not converge (try a shorter one), None
        when there is no static state (the load continuation of :func:`statics.solve` confirms it;
        without ``fallback`` every unconverged request is SOFT)."""
        if not bs:
            return []
        idx = np.array(bs)
        f = np.array(fs, float)
        pred = [self.predict(b, v) for b, v in zip(bs, fs)]
        X, H, ok = lp.settle(self.P, idx, f, np.array([p[0] for p in pred]), np.array([p[1] for p in pred]))
        out: list = [None] * len(bs)
        for i in np.flatnonzero(~ok):
            near = min(abs(p[0] - fs[i]) for p in self.pts[bs[i]])
            if near > SHORT * abs(fs[i]) or not fallback:
                out[i] = SOFT
            else:
                X[i], H[i], ok[i] = self._fallback(bs[i], fs[i])
        good = np.flatnonzero(ok)
        if good.size:
            r = _evaluate(self.design, self.P, idx[good], f[good], X[good], self.props)
            for n, i in enumerate(good):
                out[i] = {k: float(v[n]) for k, v in r.items()}
                self._store(bs[i], fs[i], X[i], H[i], out[i])
        return out

    def _fallback(self, b: int, f: float):
        P = self.P
        F, M = lp.wrench(P, np.array([b]), np.array([f]))
        lay = P.pl.lay
        case = ld.LoadCase(points=tuple(ld.PointLoad(force=tuple(F[0, i]), moment=tuple(M[0, i]), s=float(lay.s[i]))
                                        for i in range(F.shape[1])))
        near = min(self.pts[b], key=lambda p: abs(p[0] - f))
        start = stx._state(P.ch, stx.layout(P.ch, case), near[1], 1.0)
        try:
            st = stx.solve(P.ch, case, start=start)
        except stx.EquilibriumLost:
            return np.full(P.x0.size, np.nan), np.full(P.H0.shape, np.nan), False
        return st.x, near[2], True

    def _store(self, b, f, X, H, r):
        pts = self.pts[b]
        pts.append((float(f), X.copy(), H.copy(), r))
        pts.sort(key=lambda p: p[0])


def _fail_g(r: dict) -> float:
    return max(r[k] for k in FAIL_LIMITS if k in r) - 1.0


def _first_failure(S: _Search, B: int, f_lin: np.ndarray):
    """March every path to its first failure and pin it (Illinois): {b: (f, name)}; name None beyond F_CAP."""
    res: dict = {}
    st = {}
    for b in range(B):
        r0 = S.pts[b][0][3]
        if _fail_g(r0) >= 0:
            res[b] = (0.0, max((k for k in FAIL_LIMITS if k in r0), key=r0.get))
        else:
            st[b] = {"lo": (0.0, _fail_g(r0)), "hi": None, "prev": None, "side": 0, "bad": None, "soft": None}
    for _ in range(_MAX_ROUNDS):
        todo = [b for b in st if b not in res]
        if not todo:
            break
        fs = []
        for b in todo:
            s = st[b]
            (fl, gl), hi = s["lo"], s["hi"]
            if s["soft"] is not None:  # a step too long: halve it
                f = 0.5 * (fl + s["soft"])
            elif s["bad"] is not None:  # bisect on solvability between lo and the failing magnitude
                f = 0.5 * (fl + s["bad"])
            elif hi is None:
                if s["prev"] is None:
                    f = f_lin[b]
                else:
                    fp, gp = s["prev"]
                    f = fl - gl * (fl - fp) / (gl - gp) if gl != gp else 2 * fl
                    f = min(max(f, 1.1 * fl), 2.0 * fl)
                f = min(f, F_CAP)
            else:
                fh, gh = hi
                f = (fl * gh - fh * gl) / (gh - gl)
                if not fl < f < fh:
                    f = 0.5 * (fl + fh)
            fs.append(float(f))
        for b, f, r in zip(todo, fs, S.solve(todo, fs)):
            s = st[b]
            fl, gl = s["lo"]
            if r is SOFT:
                s["soft"] = f
                continue
            s["soft"] = None
            if r is None:
                s["bad"] = f if s["bad"] is None else min(s["bad"], f)
                if s["bad"] - fl <= EQ_RTOL * s["bad"]:
                    res[b] = (fl, "equilibrium")
                continue
            g = _fail_g(r)
            if abs(g) <= RTOL and s["bad"] is None:
                res[b] = (f, max((k for k in FAIL_LIMITS if k in r), key=r.get))
                continue
            if g < 0:
                s["prev"], s["lo"] = s["lo"], (f, g)
                if s["side"] == -1 and s["hi"] is not None:  # Illinois: halve the stale end's value
                    s["hi"] = (s["hi"][0], 0.5 * s["hi"][1])
                s["side"] = -1
                if s["bad"] is not None and s["bad"] - f <= EQ_RTOL * s["bad"]:
                    res[b] = (f, "equilibrium")
                elif s["hi"] is None and s["bad"] is None and f >= F_CAP:
                    res[b] = (F_CAP, None)
            else:
                s["bad"] = None  # a failure before the solve gave out: pin the failure instead
                s["hi"] = (f, g)
                if s["side"] == 1:
                    s["lo"] = (s["lo"][0], 0.5 * s["lo"][1])
                s["side"] = 1
            if s["hi"] is not None and s["hi"][0] - s["lo"][0] <= RTOL * s["hi"][0]:
                res[b] = (s["hi"][0], _name_at(S, b, s["hi"][0]))
    return res


def _name_at(S: _Search, b: int, f: float) -> str:
    r = next(p[3] for p in S.pts[b] if p[0] == f)
    return max((k for k in FAIL_LIMITS if k in r), key=r.get)


def _crossings(S: _Search, wanted: list[tuple[int, str]]) -> dict:
    """Illinois on r_key(f) = 1 for every (b, key), bracketed by the stored path states."""
    res, st = {}, {}
    for b, key in wanted:
        hi = min((p for p in S.pts[b] if p[3][key] >= 1.0), key=lambda p: p[0])
        lo = max((p for p in S.pts[b] if p[0] < hi[0]), key=lambda p: p[0])
        st[(b, key)] = {"lo": (lo[0], lo[3][key] - 1), "hi": (hi[0], hi[3][key] - 1), "side": 0, "soft": None}
    for _ in range(_MAX_ROUNDS):
        todo = [w for w in st if w not in res]
        if not todo:
            break
        fs = []
        for w in todo:
            (fl, gl), (fh, gh) = st[w]["lo"], st[w]["hi"]
            f = (fl * gh - fh * gl) / (gh - gl)
            f = f if fl < f < fh else 0.5 * (fl + fh)
            if st[w]["soft"] is not None:  # a step too long: halve it toward the lower end
                f = 0.5 * (fl + st[w]["soft"])
            fs.append(float(f))
        for w, f, r in zip(todo, fs, S.solve([w[0] for w in todo], fs)):
            s = st[w]
            s["soft"] = f if r is SOFT else None
            if r is SOFT:
                continue
            if r is None:  # not below a converged state in practice: take the bracket's top
                res[w] = s["hi"][0]
                continue
            g = r[w[1]] - 1.0
            if abs(g) <= RTOL:
                res[w] = f
                continue
            if g < 0:
                s["lo"] = (f, g)
                if s["side"] == -1:
                    s["hi"] = (s["hi"][0], 0.5 * s["hi"][1])
                s["side"] = -1
            else:
                s["hi"] = (f, g)
                if s["side"] == 1:
                    s["lo"] = (s["lo"][0], 0.5 * s["lo"][1])
                s["side"] = 1
            if s["hi"][0] - s["lo"][0] <= RTOL * s["hi"][0]:
                res[w] = s["hi"][0]
    return res


def capacities(design, ch: stx.Chain, U, base: ld.LoadCase | None = None) -> list[Capacity]:
    """Capacity along every tip wrench direction of ``U`` (B, 6), with ``base`` (e.g. gravity) applied too."""
    return _capacities(design, ch, U, base)[0]


def _capacities(design, ch, U, base):
    U = np.atleast_2d(np.asarray(U, float))
    B = U.shape[0]
    dirs = [tuple(float(v) for v in u) for u in U]
    try:
        P = lp.paths(ch, U, base if base is not None else ld.LoadCase())
    except stx.EquilibriumLost:
        return [Capacity(d, {k: 0.0 for k in LIMITS}, 0.0, 0.0, "equilibrium") for d in dirs], None
    S = _Search(design, P)
    # linear estimate of the first failure: the ratios' slopes along the tangent at f = 0
    probe = 1e-3
    X1 = P.x0[None] + probe * S.T
    r1 = _evaluate(design, P, np.arange(B), np.full(B, probe), X1, S.props)
    f_lin = np.full(B, 1.0)
    for b in range(B):
        r0 = S.pts[b][0][3]
        est = [(1.0 - r0[k]) / ((r1[k][b] - r0[k]) / probe) for k in r0
               if k != "strain_design" and r1[k][b] > r0[k]]
        if est:
            f_lin[b] = min(max(min(est), 1e-6), F_CAP)
    first = _first_failure(S, B, f_lin)
    from cppr_fab.checks.load_stability import critical

    for b, f in critical(S, {b: (v[0] if v[1] else None) for b, v in first.items()}, f_lin).items():
        first[b] = (f, "stability")
    wanted = []
    for b in range(B):
        f_fail = first[b][0]
        for k in RATIO_LIMITS:
            if k == first[b][1] or S.pts[b][0][3][k] >= 1.0:
                continue
            if any(p[3][k] >= 1.0 for p in S.pts[b] if p[0] <= f_fail):
                wanted.append((b, k))
    found = _crossings(S, wanted)
    out = []
    for b in range(B):
        f_fail, gov = first[b]
        r0 = S.pts[b][0][3]
        limits = {k: (0.0 if r0.get(k, 0.0) >= 1.0 else found.get((b, k))) for k in LIMITS}
        limits["equilibrium"] = limits["stability"] = None
        if gov is not None:
            limits[gov] = f_fail
        fails = {k: v for k, v in limits.items() if k in FAIL_LIMITS and v is not None}
        g = min(fails, key=fails.get) if fails else None
        out.append(Capacity(direction=dirs[b], limits=limits, warn=limits["strain_design"],
                            fail=fails[g] if g else None, governing=g))
    return out, S


def capacity(design, ch: stx.Chain, u, base: ld.LoadCase | None = None) -> Capacity:
    """Capacity along the tip wrench direction ``u`` (6,) (:func:`capacities` of one direction)."""
    return capacities(design, ch, [u], base)[0]


def _signed_axes(theta: float):
    from cppr_fab.model.compliance import tip_axes

    return [(f"{'+' if sign > 0 else '-'}{name}", sign * a) for name, a in tip_axes(theta).items() for sign in (1, -1)]


def tip_frame_capacities(design, ch: stx.Chain, base: ld.LoadCase | None = None, curve_steps: int = 0):
    """The capacity along ±x, ±y, ±z of the tip frame (tip forces; the frame of the state under
    ``base`` alone) as JSON-ready rows — ``cppr-fab stiffness`` and the build's report print these —
    and, with ``curve_steps``, the tip deflection along +x, +y, +z at that many even loads up to 1.25 ×
    the warning load (from the same load paths; {} without)."""
    try:
        theta = float(stx.solve(ch, base if base is not None else ld.LoadCase()).tip[2])
    except stx.EquilibriumLost:
        theta = 0.0
    axes = _signed_axes(theta)
    U = np.array([np.concatenate([a, np.zeros(3)]) for _, a in axes])
    caps, S = _capacities(design, ch, U, base)
    rows = [{"direction": name, "vector": a.tolist(), "warn_N": c.warn, "fail_N": c.fail, "governing": c.governing,
             "limits_N": c.limits} for (name, a), c in zip(axes, caps)]
    curves = {}
    if curve_steps and S is not None:
        curves = _curves(S, [0, 2, 4], [c.warn for c in (caps[0], caps[2], caps[4])], curve_steps)
    return rows, curves


def _curves(S: _Search, bs: list[int], warns: list, steps: int) -> dict:
    """Tip deflection along the load and peak strain (ratio × ε_FS) at ``steps`` even loads per path."""
    P, d = S.P, S.design
    eps = d.strain_design
    out = {}
    tops = []
    for b, w in zip(bs, warns):
        tops.append(1.25 * w if w else 1.0)
    loads = {b: [0.0] for b in bs}
    strain = {b: [S.pts[b][0][3]["strain_design"] * eps] for b in bs}
    X = {b: [P.x0] for b in bs}
    for i in range(1, steps + 1):
        req = [b for b in bs if len(loads[b]) == i]
        fs = [float(tops[bs.index(b)] * i / steps) for b in req]
        for b, f, r in zip(req, fs, S.solve(req, fs)):
            if isinstance(r, dict):
                loads[b].append(f)
                strain[b].append(r["strain_design"] * eps)
                X[b].append(next(p[1] for p in S.pts[b] if p[0] == f))
    for name, b in zip("xyz", bs):
        idx = np.full(len(loads[b]), b)
        Xs = np.array(X[b])
        ko = np.zeros((idx.size, P.ch.E))
        ko[:, P.ch.free] = Xs[:, :-1]
        F, M = lp.wrench(P, idx, np.array(loads[b]))
        o = rsp.out_of_plane(d, P.ch, ko, Xs[:, -1], P.pl.lay, F, M, S.props)
        tip = o.tip + o.d_tip
        u = P.U[b, :3]
        out[name] = {"direction": u.tolist(), "load_N": loads[b], "deflection_mm": ((tip - tip[0]) @ u).tolist(),
                     "peak_strain": strain[b]}
    return out

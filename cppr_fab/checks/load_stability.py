"""Stability of the loaded pair along a capacity load path: where it buckles as a whole, in plane.

Under a compressive tip load the planar equilibrium of :mod:`model.statics` can continue on a
branch that is no longer stable (a straight pair under an axial tip force past its Euler load:
the solve still finds the straight state). The path's state stops being stable where the tangent
stiffness ∂R/∂X of the equilibrium turns singular, i.e. det ∂R/∂X changes sign from its value at
f = 0 (a bifurcation or a limit point).

Search (per load direction, all on the load paths of :mod:`checks.load_capacity`):

1. the linear buckling estimate: the smallest positive f with det(J₀ + f J₁) = 0, J₁ = dJ/df at
   f = 0 along the path's tangent (a generalised eigenvalue problem, ``scipy.linalg.eigvals``);
2. below the governing failure, the sign of det ∂R/∂X on the path at 1.25 × that estimate and at
   the governing failure; where it has changed, the sign change is pinned by the Illinois regula
   falsi on det(J(f)) / det(J₀) to :data:`RTOL` of the load, and the last stable magnitude reported
   (a state the Broyden steps do not reach beside the singular point counts as unstable: conservative).

Out of plane the response is linear about the planar state (no geometric stiffness): a lateral
buckling is not detected (docs/loads.md). Units: N along the direction.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import eigvals

from cppr_fab.model import load_path as lp

RTOL = 1e-4  #: the critical magnitude bracketed to this share of it
_ROUNDS = 40


def linear_estimate(S, f_scale: np.ndarray) -> np.ndarray:
    """(B,) smallest positive f with det(J₀ + f J₁) = 0 (inf when none), J₁ by a forward difference
    over δ = 1e-4 × ``f_scale`` along each path's tangent (J is smooth in f: its error is O(δ))."""
    P = S.P
    B = P.U.shape[0]
    idx = np.arange(B)
    delta = 1e-4 * np.asarray(f_scale, float)
    F, M = lp.wrench(P, idx, delta)
    Jd = lp._jacobians(P, P.x0[None] + delta[:, None] * S.T, F, M)
    out = np.full(B, np.inf)
    for b in range(B):
        lam = eigvals(P.J0, -(Jd[b] - P.J0) / delta[b])
        ok = np.isfinite(lam) & (np.abs(lam.imag) <= 1e-6 * np.abs(lam)) & (lam.real > 0)
        if ok.any():
            out[b] = float(lam.real[ok].min())
    return out


def _det(S, bs, fs):
    """Signed det ∂R/∂X / det J₀ of the path states at (b, f) (solving them first; None where unsolved)."""
    rs = S.solve(list(bs), list(fs), fallback=False)
    good = [i for i, r in enumerate(rs) if isinstance(r, dict)]
    out = [None] * len(bs)
    if not good:
        return out
    P = S.P
    idx = np.array([bs[i] for i in good])
    f = np.array([fs[i] for i in good], float)
    X = np.array([next(p[1] for p in S.pts[bs[i]] if p[0] == fs[i]) for i in good])
    F, M = lp.wrench(P, idx, f)
    s0, l0 = np.linalg.slogdet(P.J0)
    s, l = np.linalg.slogdet(lp._jacobians(P, X, F, M))
    for n, i in enumerate(good):
        out[i] = float(s[n] * s0 * np.exp(np.clip(l[n] - l0, -700, 700)))
    return out


def critical(S, f_fail: dict, f_scale: np.ndarray) -> dict:
    """{b: last stable magnitude} for every path that turns unstable below its ``f_fail[b]`` (N;
    inf or None: no failure reached)."""
    est = linear_estimate(S, f_scale)
    probes = {}
    for b, fc in enumerate(est):
        top = f_fail.get(b)
        top = np.inf if top is None else top
        if not np.isfinite(fc) or fc >= top:
            continue
        probes[b] = [p for p in dict.fromkeys([min(1.25 * fc, top), top]) if np.isfinite(p) and p > 0]
    brackets = {}
    for b, fs in probes.items():
        for f, dv in zip(fs, _det(S, [b] * len(fs), fs)):
            if dv is not None and dv <= 0:
                brackets[b] = {"lo": (0.0, 1.0), "hi": (f, dv), "side": 0}
                break
    res = {}
    for _ in range(_ROUNDS):
        todo = [b for b in brackets if b not in res]
        if not todo:
            break
        fs = []
        for b in todo:
            (fl, gl), (fh, gh) = brackets[b]["lo"], brackets[b]["hi"]
            f = (fl * gh - fh * gl) / (gh - gl)
            fs.append(float(f if fl < f < fh else 0.5 * (fl + fh)))
        for b, f, dv in zip(todo, fs, _det(S, todo, fs)):
            s = brackets[b]
            if dv is None:  # unsolved beside the singular point: counted on its unstable side (conservative)
                s["hi"] = (f, s["hi"][1])
            elif dv > 0:
                s["lo"] = (f, dv)
                if s["side"] == -1:
                    s["hi"] = (s["hi"][0], 0.5 * s["hi"][1])
                s["side"] = -1
            else:
                s["hi"] = (f, dv)
                if s["side"] == 1:
                    s["lo"] = (s["lo"][0], 0.5 * s["lo"][1])
                s["side"] = 1
            if s["hi"][0] - s["lo"][0] <= RTOL * s["hi"][0]:
                res[b] = s["lo"][0]
    for b in brackets:
        res.setdefault(b, brackets[b]["lo"][0])
    return res

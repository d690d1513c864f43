"""Equilibria of one segment along many tip-load paths at once (the capacity search, docs/loads.md).

A batch of B load paths on one :class:`statics.Chain`: a base load case (gravity, loads already
applied) plus a tip wrench f_b·u_b (u_b (6,) a direction: force N and moment N·mm per unit of f).
The planar equilibria of :mod:`statics` (same unknowns, same residual) are found for every path at
once by Broyden's method ("good" update of the inverse Jacobian, Sherman–Morrison), each path from
a predicted state and the inverse Jacobian of a converged state near it, so that a step along a
path costs a few vectorised residual evaluations instead of complex-step Jacobians. A path that does
not converge in :data:`MAXIT` iterations gets a fresh complex-step Jacobian at its last iterate and
:data:`MAXIT` more; one that still fails is reported as such (the caller falls back to the load
continuation of :func:`statics.solve`). Units: mm, N, N·mm, rad.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cppr_fab.model import loads as ld
from cppr_fab.model import statics as stx

#: Broyden iterations before a fresh Jacobian (and again after it)
MAXIT = 20
#: Broyden steps after which a state that has not reduced its residual tenfold is given up
STALL = 6
#: scaled residual accepted as converged: that of :func:`statics.solve` (1/mm and mm)
TOL = 1e-11


@dataclass(frozen=True)
class Paths:
    """The batch: ``pl`` the base loads with a (zero) tip point last, ``U`` (B, 6) the tip wrench
    directions, ``x0`` (N,) the base equilibrium, ``J0`` (N, N) its Jacobian ∂R/∂X and ``H0`` the inverse."""

    ch: stx.Chain
    pl: stx.Placed
    U: np.ndarray
    x0: np.ndarray
    H0: np.ndarray
    base: stx.Loaded
    J0: np.ndarray


def with_tip(lay: ld.Layout, ch: stx.Chain) -> ld.Layout:
    """The layout plus a zero point at the tip (s = S, the last piece's end) that tip loads act on."""
    return ld.Layout(piece=np.append(lay.piece, ch.lengths.size - 1), frac=np.append(lay.frac, 1.0),
                     s=np.append(lay.s, ch.length), F=np.vstack([lay.F, np.zeros(3)]),
                     M=np.vstack([lay.M, np.zeros(3)]))


def paths(ch: stx.Chain, U, base: ld.LoadCase = ld.LoadCase()) -> Paths:
    """The batch for directions ``U`` (B, 6) on top of ``base``. Raises :class:`statics.EquilibriumLost`
    when the base load alone has no static state, ValueError for a bad base case."""
    U = np.atleast_2d(np.asarray(U, float))
    st = stx.solve(ch, base)
    pl = stx.place(ch, with_tip(stx.layout(ch, base), ch))
    J = stx.jacobian(lambda X: stx.residual(ch, X, pl), st.x)
    return Paths(ch=ch, pl=pl, U=U, x0=st.x, H0=np.linalg.inv(J), base=st, J0=J)


def wrench(P: Paths, idx: np.ndarray, f: np.ndarray):
    """Loads (F, M), each (b, P, 3), of paths ``idx`` at magnitudes ``f`` (b,), complex-safe in f."""
    f = np.asarray(f)
    F = np.broadcast_to(P.pl.lay.F, (idx.size,) + P.pl.lay.F.shape).astype(f.dtype if np.iscomplexobj(f) else float)
    M = np.broadcast_to(P.pl.lay.M, F.shape).astype(F.dtype)
    F[:, -1, :] += f[:, None] * P.U[idx, :3]
    M[:, -1, :] += f[:, None] * P.U[idx, 3:]
    return F, M


def tangent(P: Paths) -> np.ndarray:
    """(B, N) dX/df of every path at f = 0 (implicit function theorem, ∂R/∂f by the complex step)."""
    idx = np.arange(P.U.shape[0])
    F, M = wrench(P, idx, np.full(idx.size, 1j * stx._H))
    X = np.broadcast_to(P.x0, (idx.size, P.x0.size)).astype(complex)
    dR = np.imag(stx.residual(P.ch, X, P.pl, F, M)) / stx._H
    return -dR @ P.H0.T


def _jacobians(P: Paths, X: np.ndarray, F: np.ndarray, M: np.ndarray) -> np.ndarray:
    """(b, N, N) complex-step Jacobians at states X (b, N) under loads F, M (b, P, 3)."""
    b, n = X.shape
    Xc = (X[:, None, :] + 1j * stx._H * np.eye(n)[None]).reshape(b * n, n)
    R = stx.residual(P.ch, Xc, P.pl, np.repeat(F, n, axis=0), np.repeat(M, n, axis=0))
    return np.imag(R).reshape(b, n, n).transpose(0, 2, 1) / stx._H


def _broyden(P: Paths, X, H, F, M, tol: float):
    """Up to MAXIT good-Broyden steps on every state; returns X, H, converged (b,). A state whose
    residual grows past 100 × its start, or has not fallen below 0.1 × it after :data:`STALL`
    steps, is given up early (the caller retries it with a fresh Jacobian)."""
    R = stx.residual(P.ch, X, P.pl, F, M)
    norm = np.max(np.abs(R), axis=-1)
    start = np.where(np.isfinite(norm), np.maximum(norm, tol), np.inf)
    done = np.isfinite(norm) & (norm <= tol)
    alive = ~done & np.isfinite(norm)
    with np.errstate(all="ignore"):
        for it in range(MAXIT):
            a = np.flatnonzero(alive)
            if not a.size:
                break
            Ha, Rp = H[a], R[a]  # gathered once: each fancy index copies
            s = -np.einsum("bij,bj->bi", Ha, Rp)
            Xa = X[a] + s
            Ra = stx.residual(P.ch, Xa, P.pl, F[a], M[a])
            y = Ra - Rp
            Hy = np.einsum("bij,bj->bi", Ha, y)
            sH = np.einsum("bi,bij->bj", s, Ha)
            den = np.sum(s * Hy, axis=-1)
            ok = np.isfinite(den) & (np.abs(den) > 0)
            den = np.where(ok, den, 1.0)
            H[a] = Ha + np.where(ok[:, None, None], np.einsum("bi,bj->bij", s - Hy, sH) / den[:, None, None], 0.0)
            X[a], R[a] = Xa, Ra
            na = np.max(np.abs(Ra), axis=-1)
            conv = np.isfinite(na) & (na <= tol)
            done[a] = conv
            lost = ~np.isfinite(na) | (na > 100 * start[a]) | ((it + 1 >= STALL) & (na > 0.1 * start[a]))
            alive[a] = ~conv & ~lost
    return X, H, done


def settle(P: Paths, idx: np.ndarray, f: np.ndarray, X0: np.ndarray, H0: np.ndarray, tol: float = TOL):
    """Equilibria of paths ``idx`` (b,) at magnitudes ``f`` (b,) from predicted states X0 (b, N) with
    inverse Jacobians H0 (b, N, N): returns X, H (converged inverse-Jacobian estimates) and ok (b,)."""
    F, M = wrench(P, idx, f)
    X, H, ok = _broyden(P, X0.copy(), H0.copy(), F, M, tol)
    if not ok.all():  # a fresh Jacobian at the prediction: a true Newton first step, then Broyden again
        a = np.flatnonzero(~ok)
        with np.errstate(all="ignore"):
            J = _jacobians(P, X0[a], F[a], M[a])
            good = np.all(np.isfinite(J), axis=(1, 2))
            Hn = np.full(J.shape, np.nan)
            if good.any():
                try:
                    Hn[good] = np.linalg.inv(J[good])
                except np.linalg.LinAlgError:
                    good[:] = False
            good &= np.all(np.isfinite(Hn), axis=(1, 2))
        a = a[good]
        if a.size:
            Xa, Ha, oka = _broyden(P, X0[a].copy(), Hn[good], F[a], M[a], tol)
            X[a], H[a], ok[a] = Xa, Ha, oka
    return X, H, ok

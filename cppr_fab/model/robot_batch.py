"""Many load cases at many joint sets of one robot, solved together (docs/loads.md, "Robots").

The statics of :mod:`robot_loads` solve one case at one joint set; a check solves every case of a
file at every workspace sample, and the cost of a residual evaluation there is numpy's per-call
overhead, not arithmetic. So the (sample, case) **items** are stacked as rows of one evaluation:

* one layout for every item: the points of every case at every sample, a point where two items
  put one (the same segment and arc, e.g. every tip load) shared, and per item its forces and
  moments (N, N·mm, base frame), zero at the others' points — a zero load adds exactly nothing to
  any sum, so each row is that item's own residual;
* per row its joints and unloaded state (:func:`rows`): the samples of one :class:`Stack` have the
  same free elements (notch 1 held straight or not), so the same unknowns;
* a chord (modified Newton) iteration (:func:`solve_many`) from the exact Jacobian of each
  sample's unloaded state (shared by its cases), its convergence judged on the true residual;
  an item it does not settle is left to :func:`robot_loads.solve_x` (Newton with line search,
  hybr, load continuation).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from cppr_fab.model import robot_loads as rl
from cppr_fab.model import statics as stx


@dataclass(frozen=True)
class Stack:
    """S set-ups (:func:`robot_loads.setup`) of one robot and element count with the same free
    elements, and what differs between them stacked: ``z0`` (S,) mm, ``q``, ``theta``, ``arc`` (S, K)
    mm, rad, mm; per chain the unloaded ``tau0`` (S,) N, ``ko0`` (S, E) 1/mm and the transmissions' ``EI_t``
    (S, n) N·mm² (None without); ``x0`` (S, N) the unloaded unknowns."""

    setups: tuple[rl.Setup, ...]
    z0: np.ndarray
    q: np.ndarray
    theta: np.ndarray
    arc: np.ndarray
    tau0: tuple
    ko0: tuple
    EI_t: tuple
    x0: np.ndarray

    @property
    def S(self) -> int:
        return len(self.setups)


def free_key(su: rl.Setup) -> tuple:
    """Which elements of every chain may bend: set-ups with equal keys stack."""
    return tuple(tuple(bool(v) for v in c.free) for c in su.chains)


def stack(setups) -> Stack:
    """The set-ups as one :class:`Stack`. ValueError when their free elements differ."""
    sus = tuple(setups)
    if len({free_key(su) for su in sus}) != 1:
        raise ValueError("stacked set-ups must have the same free elements (group them by free_key)")
    K = len(sus[0].chains)
    per = [[su.chains[i] for su in sus] for i in range(K)]
    return Stack(setups=sus, z0=np.array([su.z0 for su in sus]), q=np.stack([su.q for su in sus]),
                 theta=np.stack([su.theta for su in sus]),
                 arc=np.stack([su.arc for su in sus]), tau0=tuple(np.array([c.tau0 for c in cs]) for cs in per),
                 ko0=tuple(np.stack([c.ko0 for c in cs]) for cs in per),
                 EI_t=tuple(None if cs[0].pairs.EI_t is None else np.stack([c.pairs.EI_t for c in cs]) for cs in per),
                 x0=np.stack([rl.unloaded_x(su) for su in sus]))


def rows(st: Stack, which) -> rl.Setup:
    """A set-up whose joints and unloaded state are per row: row b is sample ``which[b]``."""
    which = np.asarray(which, int)
    base = st.setups[0]
    chains = []
    for i, ch in enumerate(base.chains):
        p = ch.pairs if st.EI_t[i] is None else dataclasses.replace(ch.pairs, EI_t=st.EI_t[i][which])
        chains.append(dataclasses.replace(ch, tau0=st.tau0[i][which, None], ko0=st.ko0[i][which], pairs=p))
    return dataclasses.replace(base, z0=st.z0[which], q=st.q[which], theta=st.theta[which], arc=st.arc[which],
                               chains=tuple(chains))


def loads_many(st: Stack, cases) -> rl.Loads:
    """Every case at every sample of ``st`` on one layout (module docstring): a :class:`robot_loads.Loads`
    whose F, M are (S·C, P, 3), row s·C + c the case c at sample s. Errors as :func:`robot_loads.loads`."""
    slot: dict = {}
    items = []
    for su in st.setups:
        for case in cases:
            ride, s, F, M = rl._points(su, case)
            items.append(([slot.setdefault((r, v), len(slot)) for r, v in zip(ride, s)], F, M))
    P = len(slot)
    F, M = np.zeros((len(items), P, 3)), np.zeros((len(items), P, 3))
    for row, (at, Fi, Mi) in enumerate(items):
        np.add.at(F[row], at, Fi)
        np.add.at(M[row], at, Mi)
    keys = list(slot)
    return rl._laid(st.setups[0], np.array([k[0] for k in keys], int), np.array([k[1] for k in keys], float), F, M)


def take(lo: rl.Loads, which) -> rl.Loads:
    """The rows ``which`` of a several-row :class:`robot_loads.Loads`."""
    lays = tuple(dataclasses.replace(l, F=l.F[which], M=l.M[which]) for l in lo.lays)
    return dataclasses.replace(lo, F=lo.F[which], M=lo.M[which], lays=lays)


#: the chord iteration (:func:`solve_many`) takes an item's own Jacobian once its residual falls by
#: less than this factor in a step (from the unloaded Jacobian a step gains about 1e-2 on the
#: Sec. V robot's checks)
_REFRESH = 0.1


def _complex_step(st: Stack, which, lo: rl.Loads, X: np.ndarray):
    """Residuals R (B, N) and Jacobians ∂R/∂x (B, N, N) of B items, row b at sample ``which[b]`` under
    the loads of row b of ``lo`` at unknowns X[b], by the complex step: one batched evaluation of
    B·N columns."""
    B, n = X.shape
    Xc = (X[:, None, :] + 1j * stx._H * np.eye(n)[None]).reshape(-1, n)
    Fc = rl.residual(rows(st, np.repeat(which, n)), lo, Xc).reshape(B, n, n)
    return Fc[:, 0].real, np.imag(Fc).transpose(0, 2, 1) / stx._H


def unloaded_jacobians(st: Stack, lo: rl.Loads) -> np.ndarray:
    """∂R/∂x (S, N, N) of every sample's unloaded problem at its unloaded state (one batched
    complex-step evaluation, N columns per sample; ``lo`` only lends its layout)."""
    C = lo.F.shape[0] // st.S
    zero = rl.scaled(take(lo, np.arange(st.S) * C), 0.0)
    return _complex_step(st, np.arange(st.S), zero, st.x0)[1]


def solve_many(st: Stack, lo: rl.Loads, tol: float = 1e-11, maxit: int = 40):
    """The unknowns (S·C, N) at equilibrium of every item of ``lo`` (:func:`loads_many` of C cases on
    ``st``) and whether each converged (S·C,), by a chord (modified Newton) iteration of all items at once.

    Every item starts at its sample's unloaded state with that state's exact Jacobian (of the
    unloaded problem: one per sample, shared by its cases) and keeps it while its residual falls by
    ``_REFRESH`` or more per step; where it falls slower the next evaluation also takes the item's
    own Jacobian there (complex step, N columns). An item stops when its true residual, evaluated
    at its current unknowns, is ≤ ``tol`` — the criterion of :func:`robot_loads.solve_x`; the
    Jacobian only steers. A step that does not lower the residual is taken back and redone with the
    item's own Jacobian; if that full Newton step fails too, or ``maxit`` evaluations pass, the item
    is given up (ok False). Zero-load items get the unloaded state.
    """
    I = lo.F.shape[0]
    C = I // st.S
    sample = np.arange(I) // C
    X = st.x0[sample].copy()
    n = X.shape[1]
    ok = ~(np.any(lo.F.reshape(I, -1), axis=1) | np.any(lo.M.reshape(I, -1), axis=1))
    live = ~ok
    if not live.any():
        return X, ok
    J = unloaded_jacobians(st, lo)[sample]
    fresh = np.zeros(I, bool)  # the next evaluation takes the item's own Jacobian at its unknowns
    just = np.zeros(I, bool)  # the last step used a Jacobian taken where it started
    prev_x, prev_err = X.copy(), np.full(I, np.inf)
    with np.errstate(all="ignore"):
        for _ in range(maxit):
            if not live.any():
                break
            R = np.zeros((I, n))
            jac = np.flatnonzero(live & fresh)
            if jac.size:
                R[jac], J[jac] = _complex_step(st, sample[jac], take(lo, jac), X[jac])
            real = np.flatnonzero(live & ~fresh)
            if real.size:
                R[real] = rl.residual(rows(st, sample[real]), take(lo, real), X[real])
            err = np.max(np.abs(R), axis=1)
            move = np.zeros(I, bool)
            for c in np.flatnonzero(live):
                if not np.isfinite(err[c]) or err[c] >= prev_err[c]:  # the step to here failed
                    if just[c]:
                        live[c] = False
                    else:
                        X[c], prev_err[c], fresh[c] = prev_x[c], np.inf, True
                elif err[c] <= tol:
                    ok[c], live[c] = True, False
                else:
                    just[c] = fresh[c]
                    fresh[c] = not just[c] and err[c] > _REFRESH * prev_err[c]
                    move[c] = True
            m = np.flatnonzero(move)
            if m.size:
                try:
                    dx = np.linalg.solve(J[m], -R[m][..., None])[..., 0]
                except np.linalg.LinAlgError:
                    live[m] = False
                    continue
                prev_x[m], prev_err[m] = X[m], err[m]
                X[m] = X[m] + dx
    return X, ok
